"""Body shape: segment lengths, joint offsets and cone radii, separate from any pose.

A :class:`BodyShape` says how big each of the 15 truncated cones is and where each joint sits in
its parent's frame (frames as in :mod:`humantrack.body.layout`). It stores no pose: the same shape
is used with every state of a sequence. :meth:`BodyShape.cone_table` turns it into the plain
arrays the kinematics and rasteriser kernels read.

Cone geometry
-------------
Each part is a truncated cone between a *proximal* and a *distal* end point (HumanEva's naming,
which the 15 evaluation markers use; for the torso the proximal end is the neck and the distal
end is the pelvis). Its cross-section is an ellipse with semi-axis ``r`` along the width axis
``u`` and ``depth_ratio * r`` along the depth axis ``v``; ``r`` varies linearly from the proximal
radius to the distal radius. Only the pelvis and torso are elliptical by default.

Default radii
-------------
Radii are fractions of the stature (head top to floor), chosen to approximate typical adult
circumferences and breadths divided as a circle's (for example mid-thigh circumference about
0.31 of stature, head breadth about 0.09). They are a documented starting point, not a
measurement of any subject; :func:`humantrack.io.retarget.estimate_shape` scales them to a
subject's stature and takes lengths from motion capture.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field, replace

import numpy as np

from humantrack.body.layout import N_PARTS, PART_NAMES
from humantrack.errors import InputError

__all__ = [
    "BodyShape",
    "ConeTable",
    "DEFAULT_RADIUS_RATIOS",
    "DEFAULT_DEPTH_RATIOS",
    "STATURE_RANGE_MM",
    "SubjectMeasurements",
    "WINTER_STATURE_RATIOS",
    "shape_from_stature",
]

#: Standing heights (mm, inclusive) the tracker takes for a person: a stature from a visual
#: hull, a sequence's ``init_joints.csv`` or the configuration outside it is refused or not
#: used. Adults of the HumanEva kind; a small child or a very tall adult is outside.
STATURE_RANGE_MM: tuple[float, float] = (1200.0, 2100.0)

#: (proximal, distal) radius as a fraction of stature, per part, in :data:`PART_NAMES` order.
DEFAULT_RADIUS_RATIOS: dict[str, tuple[float, float]] = {
    "pelvis": (0.085, 0.092),
    "torso": (0.095, 0.082),
    "head": (0.034, 0.050),
    "upper_arm_l": (0.028, 0.022),
    "lower_arm_l": (0.022, 0.016),
    "hand_l": (0.018, 0.014),
    "upper_arm_r": (0.028, 0.022),
    "lower_arm_r": (0.022, 0.016),
    "hand_r": (0.018, 0.014),
    "thigh_l": (0.050, 0.033),
    "shin_l": (0.032, 0.022),
    "foot_l": (0.028, 0.022),
    "thigh_r": (0.050, 0.033),
    "shin_r": (0.032, 0.022),
    "foot_r": (0.028, 0.022),
}

#: Depth semi-axis over width semi-axis, per part; 1 is a circular cross-section.
DEFAULT_DEPTH_RATIOS: dict[str, float] = {"pelvis": 0.65, "torso": 0.65}


@dataclass(frozen=True)
class ConeTable:
    """Plain arrays describing the 15 parts, in part-local coordinates, for the kernels.

    Attributes
    ----------
    offsets : (15, 3) ndarray
        Each part's joint in its parent's frame, mm (the root's is zero).
    proximal, distal : (15, 3) ndarray
        End points of each cone in the part's own frame, mm.
    u, v : (15, 3) ndarray
        Unit width and depth axes of the cross-section, perpendicular to the cone axis.
    radii : (15, 2, 2) ndarray
        ``radii[p, e, a]``: semi-axis along ``u`` (a=0) and ``v`` (a=1) at the proximal (e=0)
        and distal (e=1) end, mm.
    """

    offsets: np.ndarray
    proximal: np.ndarray
    distal: np.ndarray
    u: np.ndarray
    v: np.ndarray
    radii: np.ndarray


def _mirror(vec: np.ndarray) -> np.ndarray:
    return np.array([vec[0], -vec[1], vec[2]], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class BodyShape:
    """Sizes of the 15-part body, in millimetres; no pose.

    Attributes
    ----------
    torso_length : float
        Pelvis centre (root) to the neck joint (torso proximal end).
    head_length : float
        Neck joint to head top.
    pelvis_length : float
        Root down to the lower end of the pelvis cone (about crotch height).
    hip_offset : (3,) ndarray
        Left hip joint in the pelvis frame (forward, left, up); the right hip mirrors it.
    shoulder_offset : (3,) ndarray
        Left shoulder joint relative to the neck joint, in the torso frame (forward, left, up);
        the right shoulder mirrors it.
    upper_arm_length, lower_arm_length, hand_length : float
        Shoulder to elbow, elbow to wrist, wrist to hand end.
    thigh_length, shin_length : float
        Hip to knee, knee to ankle.
    foot_length : float
        Ankle to the end of the foot cone (toes).
    foot_tilt : float
        Angle (radians) the foot axis points below the forward direction at rest.
    radii : (15, 2) ndarray
        Proximal and distal width radius of each part.
    depth_ratio : (15,) ndarray
        Depth semi-axis over width semi-axis of each part.
    """

    torso_length: float = 520.0
    head_length: float = 270.0
    pelvis_length: float = 160.0
    hip_offset: np.ndarray = field(default_factory=lambda: np.array([0.0, 90.0, -95.0]))
    shoulder_offset: np.ndarray = field(default_factory=lambda: np.array([0.0, 175.0, -45.0]))
    upper_arm_length: float = 290.0
    lower_arm_length: float = 250.0
    hand_length: float = 170.0
    thigh_length: float = 430.0
    shin_length: float = 420.0
    foot_length: float = 170.0
    foot_tilt: float = float(np.deg2rad(25.0))
    radii: np.ndarray = field(default_factory=lambda: BodyShape.default_radii(1750.0))
    depth_ratio: np.ndarray = field(default_factory=lambda: BodyShape.default_depth_ratios())

    def __post_init__(self) -> None:
        for name in ("hip_offset", "shoulder_offset"):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise InputError(f"BodyShape.{name}: expected 3 finite values, got {arr!r}")
            object.__setattr__(self, name, arr)
        radii = np.asarray(self.radii, dtype=np.float64)
        if radii.shape != (N_PARTS, 2) or not np.all(radii > 0):
            raise InputError(f"BodyShape.radii: expected ({N_PARTS}, 2) positive values")
        depth = np.asarray(self.depth_ratio, dtype=np.float64)
        if depth.shape != (N_PARTS,) or not np.all(depth > 0):
            raise InputError(f"BodyShape.depth_ratio: expected ({N_PARTS},) positive values")
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "depth_ratio", depth)
        for name in self.length_names():
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= 0:
                raise InputError(f"BodyShape.{name}: expected a positive length, got {value}")

    @staticmethod
    def length_names() -> tuple[str, ...]:
        """Names of the scalar length fields."""
        return (
            "torso_length",
            "head_length",
            "pelvis_length",
            "upper_arm_length",
            "lower_arm_length",
            "hand_length",
            "thigh_length",
            "shin_length",
            "foot_length",
        )

    @staticmethod
    def default_radii(stature: float) -> np.ndarray:
        """Default (proximal, distal) width radii for a subject of ``stature`` mm, (15, 2)."""
        return np.array([DEFAULT_RADIUS_RATIOS[p] for p in PART_NAMES]) * float(stature)

    @staticmethod
    def default_depth_ratios() -> np.ndarray:
        """Default depth-over-width ratio of every part, (15,)."""
        return np.array([DEFAULT_DEPTH_RATIOS.get(p, 1.0) for p in PART_NAMES])

    def replace(self, **changes: object) -> BodyShape:
        """A copy with some fields changed."""
        return replace(self, **changes)

    def allclose(self, other: BodyShape, atol: float = 1e-9) -> bool:
        """Whether every field of ``other`` equals this shape's to ``atol``."""
        a, b = self.to_dict(), other.to_dict()
        return all(np.allclose(a[k], b[k], atol=atol, rtol=0) for k in a)

    def to_dict(self) -> dict[str, float | list]:
        """Plain-Python form for TOML/JSON files (radians for the foot tilt)."""
        out: dict[str, float | list] = {k: float(getattr(self, k)) for k in self.length_names()}
        out["foot_tilt"] = float(self.foot_tilt)
        out["hip_offset"] = self.hip_offset.tolist()
        out["shoulder_offset"] = self.shoulder_offset.tolist()
        out["radii"] = self.radii.tolist()
        out["depth_ratio"] = self.depth_ratio.tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict) -> BodyShape:
        """Inverse of :meth:`to_dict`."""
        return cls(**{k: (np.asarray(v) if isinstance(v, list) else v) for k, v in data.items()})

    def cone_table(self) -> ConeTable:
        """The part-local geometry of every cone, as plain arrays (see :class:`ConeTable`)."""
        z = np.array([0.0, 0.0, 1.0])
        x = np.array([1.0, 0.0, 0.0])
        y = np.array([0.0, 1.0, 0.0])
        offsets = np.zeros((N_PARTS, 3))
        proximal = np.zeros((N_PARTS, 3))
        distal = np.zeros((N_PARTS, 3))
        u = np.tile(y, (N_PARTS, 1))
        v = np.tile(x, (N_PARTS, 1))
        idx = {name: i for i, name in enumerate(PART_NAMES)}

        distal[idx["pelvis"]] = -self.pelvis_length * z
        proximal[idx["torso"]] = self.torso_length * z  # neck end; distal end is the root
        offsets[idx["head"]] = self.torso_length * z
        distal[idx["head"]] = self.head_length * z
        tilt = np.array([np.cos(self.foot_tilt), 0.0, -np.sin(self.foot_tilt)])
        foot_v = np.cross(tilt, y)
        for side, mirror in (("l", False), ("r", True)):
            shoulder = _mirror(self.shoulder_offset) if mirror else self.shoulder_offset
            hip = _mirror(self.hip_offset) if mirror else self.hip_offset
            offsets[idx[f"upper_arm_{side}"]] = shoulder + self.torso_length * z
            distal[idx[f"upper_arm_{side}"]] = -self.upper_arm_length * z
            offsets[idx[f"lower_arm_{side}"]] = -self.upper_arm_length * z
            distal[idx[f"lower_arm_{side}"]] = -self.lower_arm_length * z
            offsets[idx[f"hand_{side}"]] = -self.lower_arm_length * z
            distal[idx[f"hand_{side}"]] = -self.hand_length * z
            offsets[idx[f"thigh_{side}"]] = hip
            distal[idx[f"thigh_{side}"]] = -self.thigh_length * z
            offsets[idx[f"shin_{side}"]] = -self.thigh_length * z
            distal[idx[f"shin_{side}"]] = -self.shin_length * z
            offsets[idx[f"foot_{side}"]] = -self.shin_length * z
            distal[idx[f"foot_{side}"]] = self.foot_length * tilt
            v[idx[f"foot_{side}"]] = foot_v
        radii = np.empty((N_PARTS, 2, 2))
        radii[:, :, 0] = self.radii
        radii[:, :, 1] = self.radii * self.depth_ratio[:, None]
        return ConeTable(offsets, proximal, distal, u, v, radii)


def _shape_key(shape: BodyShape) -> tuple:
    """Every field of a shape as hashable values (arrays as bytes): equal keys, equal tables."""
    values = (getattr(shape, f.name) for f in dataclasses.fields(shape))
    return tuple(v.tobytes() if isinstance(v, np.ndarray) else v for v in values)


def cached_cone_table(shape: BodyShape) -> ConeTable:
    """:meth:`BodyShape.cone_table`, kept on the shape object with the key of its fields.

    For the kernels' wrappers, which need the table thousands of times per frame of a track
    (building it takes longer than scoring a few particles); arrays of the shape changed in
    place change the key, so the table is rebuilt. The arrays are shared: do not modify them.
    """
    key = _shape_key(shape)
    cached = shape.__dict__.get("_cone_table_cache")
    if cached is not None and cached[0] == key:
        return cached[1]
    table = shape.cone_table()
    object.__setattr__(shape, "_cone_table_cache", (key, table))
    return table


#: Heights above the floor and segment lengths as fractions of the stature H, from the
#: segment-length figure of D. A. Winter, "Biomechanics and Motor Control of Human Movement"
#: (after Drillis and Contini): ankle, knee, hip joint and shoulder heights; upper arm, forearm
#: and hand lengths; shoulder width (the shoulders' half of it on either side).
WINTER_STATURE_RATIOS: dict[str, float] = {
    "ankle_height": 0.039,
    "knee_height": 0.285,
    "hip_height": 0.530,
    "shoulder_height": 0.818,
    "upper_arm": 0.186,
    "forearm": 0.146,
    "hand": 0.108,
    "shoulder_width": 0.259,
}


def shape_from_stature(stature: float, ratios: dict[str, float] | None = None) -> BodyShape:
    """A body of human proportions standing ``stature`` mm tall at rest, from that alone.

    The heights of the ankle, knee, hip and shoulder joints and the arm segments are Winter's
    fractions of the stature (:data:`WINTER_STATURE_RATIOS`); the head's top is at the stature.
    What the figure does not give is the default :class:`BodyShape`'s fraction of its own rest
    height (:func:`humantrack.body.kinematics.rest_height`, 1845 mm): the pelvis centre above
    the hip joints, the hips' half spacing, the pelvis cone below the centre, the neck joint
    above the shoulders and the foot's length. The foot is tilted so that its toe end touches
    the floor with the ankle at Winter's height; the radii are
    :meth:`BodyShape.default_radii` of the stature.

    Scaled as a whole instead, the default body's upper arm and forearm would be 0.29 of the
    stature (Winter's: 0.33), its ankles 0.060 of it above the floor (0.039) and its shoulder
    joints 0.19 of it apart (0.26).

    Parameters
    ----------
    stature : float
        Standing height, mm (head top to floor).
    ratios : dict of str to float, optional
        Fractions that replace some of :data:`WINTER_STATURE_RATIOS` (same keys), for a
        subject whose proportions were measured or fitted
        (:mod:`humantrack.tracking.length_fit`); the head's top stays at the stature.

    Returns
    -------
    BodyShape

    Raises
    ------
    InputError
        When ``stature`` is not a positive finite number, a key of ``ratios`` is not one of
        :data:`WINTER_STATURE_RATIOS`, or the heights do not rise ankle < knee < hip <
        shoulder < stature.

    References
    ----------
    .. [1] D. A. Winter, "Biomechanics and Motor Control of Human Movement", 4th ed., Wiley,
       2009, chapter 4 (segment lengths as fractions of body height, after R. Drillis and
       R. Contini, "Body segment parameters", report 1166-03, New York University, 1966).
    """
    h = float(stature)
    if not np.isfinite(h) or h <= 0:
        raise InputError(f"stature: expected a positive height in mm, got {stature!r}")
    w = dict(WINTER_STATURE_RATIOS)
    unknown = sorted(set(ratios or {}) - set(w))
    if unknown:
        raise InputError(f"ratios: unknown {unknown}; expected keys of {sorted(w)}")
    w.update({k: float(v) for k, v in (ratios or {}).items()})
    heights = [w["ankle_height"], w["knee_height"], w["hip_height"], w["shoulder_height"], 1.0]
    if not all(0.0 < a < b for a, b in zip(heights, heights[1:], strict=False)):
        raise InputError(f"ratios: expected 0 < ankle < knee < hip < shoulder < 1, got {heights}")
    if min(w.values()) <= 0.0:
        raise InputError(f"ratios: expected positive fractions, got {w}")
    base = BodyShape()
    base_height = _DEFAULT_REST_HEIGHT
    drop = -base.hip_offset[2] / base_height * h
    neck_over_shoulder = -base.shoulder_offset[2] / base_height * h
    root = w["hip_height"] * h + drop
    neck = w["shoulder_height"] * h + neck_over_shoulder
    radii = BodyShape.default_radii(h)
    foot = base.foot_length / base_height * h
    toe_radius = radii[PART_NAMES.index("foot_l"), 1]
    tilt = np.arcsin(np.clip((w["ankle_height"] * h - toe_radius) / foot, 0.0, 1.0))
    return BodyShape(
        torso_length=neck - root,
        head_length=h - neck,
        pelvis_length=base.pelvis_length / base_height * h,
        hip_offset=np.array([0.0, base.hip_offset[1] / base_height * h, -drop]),
        shoulder_offset=np.array([0.0, 0.5 * w["shoulder_width"] * h, -neck_over_shoulder]),
        upper_arm_length=w["upper_arm"] * h,
        lower_arm_length=w["forearm"] * h,
        hand_length=w["hand"] * h,
        thigh_length=(w["hip_height"] - w["knee_height"]) * h,
        shin_length=(w["knee_height"] - w["ankle_height"]) * h,
        foot_length=foot,
        foot_tilt=float(tilt),
        radii=radii,
    )


#: Rest height (mm) of the default :class:`BodyShape`, head top over its lowest point (the toe
#: end of its tilted foot, less that cone's radius); ``tests/test_start_height.py`` checks it
#: against :func:`humantrack.body.kinematics.rest_height`.
_DEFAULT_REST_HEIGHT = 1845.345


@dataclass(frozen=True)
class SubjectMeasurements:
    """What is known of the subject's size without a ``groundtruth/shape.toml``.

    Attributes
    ----------
    height_mm : float
        Standing height, mm: 0 (unknown) or 1200 to 2100 (:data:`STATURE_RANGE_MM`). Without a
        body shape, the automatic start builds its body from it (:func:`shape_from_stature`)
        instead of from the visual hull's height, and the start from ``init_joints.csv``
        sizes the radii, hands and feet with it instead of the markers' estimate (the segment
        lengths still come from the markers).
    """

    height_mm: float = 0.0

    def __post_init__(self) -> None:
        h = self.height_mm
        lo, hi = STATURE_RANGE_MM
        number = isinstance(h, int | float) and not isinstance(h, bool)
        if not number or not (h == 0 or lo <= h <= hi):
            raise InputError(
                f"expected 0 (unknown) or a standing height in [{lo:.0f}, {hi:.0f}] mm, found "
                f"{h!r}",
                field="height_mm",
            )

    @property
    def height(self) -> float | None:
        """The standing height, mm, or None when it is unknown."""
        return float(self.height_mm) if self.height_mm else None
