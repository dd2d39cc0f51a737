"""Read Acclaim ASF/AMC motion capture (as in the CMU database) and compute joint positions.

The ASF file holds the skeleton (bone directions, lengths, local axes, degrees of freedom and
hierarchy); the AMC file holds one set of DOF values per bone per frame. `joint_positions` runs
forward kinematics and returns the root and every bone's END point in humantrack's world frame:
millimetres, z up. ASF lengths are converted by mm = value * 25.4 / ``:units length``, and the
y-up ASF world (x_c, y_c, z_c) becomes (x, y, z) = (x_c, -z_c, y_c), a +90 degree rotation
about x (`CMU_TO_WORLD`).

Rotation conventions (column vectors; rotations about fixed axes, applied in the order
written): ``axis a_x a_y a_z XYZ`` gives ``C = Rz(a_z) @ Ry(a_y) @ Rx(a_x)``; ``dof rx ry rz``
gives ``M = Rz @ Ry @ Rx`` of the frame's values. A bone's local rotation is
``L = C @ M @ C^-1`` and its global rotation ``R = R_parent @ L``.

References
----------
.. [1] M. Schafer, "Acclaim Skeleton File Definition V1.10", Acclaim Entertainment, 1994.
.. [2] "Acclaim ASF/AMC", University of Wisconsin CS 838 course notes, 1999,
   http://research.cs.wisc.edu/graphics/Courses/cs-838-1999/Jeff/ASF-AMC.html
.. [3] CMU Graphics Lab Motion Capture Database, http://mocap.cs.cmu.edu/ (created with funding
   from NSF EIA-0196217).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from humantrack.errors import InputError, MocapError

__all__ = [
    "CMU_TO_WORLD",
    "AmcMotion",
    "AsfBone",
    "AsfRoot",
    "AsfSkeleton",
    "MocapPositions",
    "joint_positions",
    "load_cmu_clip",
    "read_amc",
    "read_asf",
    "resample",
]

#: Rotation taking ASF/CMU (y-up) coordinates to humantrack's (z-up): (x_c, -z_c, y_c).
CMU_TO_WORLD = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])

_ROOT_CHANNELS = ("tx", "ty", "tz", "rx", "ry", "rz")
_BONE_KEYS = ("id", "name", "direction", "length", "axis", "dof", "limits", "bodymass", "cofmass")
_Lines = list[tuple[int, list[str]]]


@dataclass(frozen=True)
class AsfBone:
    """One bone of an ASF skeleton (angles in radians, lengths in file units)."""

    id: int
    name: str
    parent: str  #: ``"root"`` for bones hanging off the root
    direction: np.ndarray  #: (3,) unit rest-pose direction in the ASF world (y up)
    length: float  #: file units; times `AsfSkeleton.mm_per_unit` for mm
    axis: np.ndarray  #: (3,) the ``axis`` angles about x, y, z
    axis_order: str  #: order the axis angles are applied in, e.g. ``"XYZ"``
    C: np.ndarray  #: (3, 3) local axis frame, the axis rotations composed in `axis_order`
    dof: tuple[str, ...]  #: rotational DOFs in the order of their AMC values
    limits: tuple[tuple[float, float], ...]  #: (low, high) per DOF as written, or empty


@dataclass(frozen=True)
class AsfRoot:
    """The ``:root`` section; `position` and `orientation` are pre-set offsets."""

    order: tuple[str, ...]  #: AMC root channels; rotations applied in this order, fixed axes
    axis: str  #: order the orientation angles are applied in
    position: np.ndarray  #: (3,) file units
    orientation: np.ndarray  #: (3,) radians
    C: np.ndarray  #: (3, 3) orientation composed in `axis` order


@dataclass(frozen=True)
class AsfSkeleton:
    """A parsed ASF skeleton; angles are stored in radians whatever ``angle_unit`` says."""

    path: Path
    mass_unit: float  #: ``:units mass``
    length_unit: float  #: ``:units length``; mm = value * 25.4 / length_unit
    angle_unit: str  #: ``"deg"`` or ``"rad"`` as written
    root: AsfRoot
    bones: dict[str, AsfBone]  #: in file order

    @property
    def mm_per_unit(self) -> float:
        """Millimetres per ASF length unit, 25.4 / `length_unit`."""
        return 25.4 / self.length_unit

    @property
    def dofs(self) -> dict[str, tuple[str, ...]]:
        """AMC channels of ``"root"`` (its ``order``) and of every bone (its ``dof``)."""
        return {"root": self.root.order} | {b.name: b.dof for b in self.bones.values()}

    def topological_order(self) -> list[str]:
        """Bone names, every parent before its children (depth first, file order)."""
        children: dict[str, list[str]] = {}
        for bone in self.bones.values():
            children.setdefault(bone.parent, []).append(bone.name)
        out: list[str] = []
        stack = list(reversed(children.get("root", [])))
        while stack:
            name = stack.pop()
            out.append(name)
            stack.extend(reversed(children.get(name, [])))
        return out


@dataclass(frozen=True)
class AmcMotion:
    """DOF values read from an AMC file, checked against `skeleton`.

    `values` maps each bone and ``"root"`` to an array of shape (T, n_dof) whose columns follow
    `AsfSkeleton.dofs` (zero-DOF bones: shape (T, 0)); angles in degrees if `degrees`.
    """

    path: Path
    skeleton: AsfSkeleton
    frame_numbers: np.ndarray  #: (T,) int64, as written (consecutive)
    values: dict[str, np.ndarray]
    degrees: bool

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.frame_numbers.shape[0])


@dataclass(frozen=True)
class MocapPositions:
    """Joint positions over time in humantrack's world frame (mm, z up)."""

    names: list[str]  #: ``"root"`` then one name per bone; a bone's position is its END point
    positions: np.ndarray  #: (T, J, 3) float64 world positions in mm
    rate_hz: float  #: frame i is at ``i / rate_hz`` seconds after frame 0
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        shape = self.positions.shape
        if len(shape) != 3 or shape[1:] != (len(self.names), 3):
            raise InputError(f"positions must have shape (T, {len(self.names)}, 3), not {shape}")
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise InputError(f"rate_hz must be a positive number, found {self.rate_hz}")
        object.__setattr__(self, "_index", {n: i for i, n in enumerate(self.names)})

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.positions.shape[0])

    def joint(self, name: str) -> np.ndarray:
        """Positions of joint `name`, shape (T, 3) in mm (a view). KeyError if unknown."""
        if name not in self._index:
            raise KeyError(f"no joint {name!r}; the joints are {', '.join(self.names)}")
        return self.positions[:, self._index[name], :]


def _axis_rotation(axis: str, angle: np.ndarray) -> np.ndarray:
    """Rotations by `angle` (shape (T,), radians) about coordinate axis x, y or z: (T, 3, 3)."""
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*angle.shape, 3, 3))
    out[..., 3 - i - j, 3 - i - j] = 1.0
    out[..., i, i], out[..., i, j], out[..., j, i], out[..., j, j] = c, -s, s, c
    return out


def _compose(axes: str, angles: np.ndarray) -> np.ndarray:
    """(T, 3, 3): rotate by angles (T, len(axes)) about ``axes[0]`` first, then ``axes[1]``..."""
    out = np.broadcast_to(np.eye(3), (angles.shape[0], 3, 3)).copy()
    for n, ax in enumerate(axes.lower()):
        out = _axis_rotation(ax, angles[:, n]) @ out
    return out


def _error(
    path: Path, line: int | None, msg: str, bone: str | None = None, frame: int | None = None
) -> MocapError:
    """A MocapError naming the file, line, bone and frame."""
    return MocapError(f"line {line}: {msg}" if line else msg, path=path, frame=frame, field=bone)


def _lines(path: Path) -> Iterator[tuple[int, list[str]]]:
    """Yield (line number, tokens) without comments; commas and parentheses are spaces."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise _error(path, None, f"cannot read the file: {exc}") from exc
    for num, raw in enumerate(text.splitlines(), start=1):
        tokens = raw.split("#", 1)[0].replace(",", " ").replace("(", " ").replace(")", " ")
        if tokens.split():
            yield num, tokens.split()


def _floats(tokens: list[str], n: int, path: Path, line: int, what: str, bone: str | None):
    """The first `n` tokens as a float array, else a MocapError saying what was found."""
    found = " ".join(tokens)
    if len(tokens) < n:
        raise _error(path, line, f"{what} needs {n} numbers, found {found!r}", bone)
    try:
        return np.array([float(t) for t in tokens[:n]])
    except ValueError:
        raise _error(path, line, f"{what} expects numbers, found {found!r}", bone) from None


def _parse_bone(block: _Lines, path: Path, to_rad: float, start: int) -> AsfBone:
    """One ``begin ... end`` block of ``:bonedata`` (parent left empty)."""
    bone: dict = {"id": 0, "dof": (), "limits": []}
    name, in_limits = None, False
    for num, tok in block:
        key, rest = tok[0].lower(), tok[1:]
        if key == "limits" or (in_limits and key not in _BONE_KEYS):
            pairs = rest if key == "limits" else tok
            if len(pairs) % 2:
                raise _error(path, num, f"limits come in (low high) pairs, found {pairs}", name)
            vals = _floats(pairs, len(pairs), path, num, "limits", name)
            bone["limits"].extend(zip(vals[::2].tolist(), vals[1::2].tolist(), strict=True))
            in_limits = True
            continue
        in_limits = False
        if key == "name" and rest:
            name = bone["name"] = rest[0]
        elif key == "id":
            bone["id"] = int(_floats(rest, 1, path, num, "id", name)[0])
        elif key == "direction":
            bone["direction"] = _floats(rest, 3, path, num, "direction", name)
        elif key == "length":
            bone["length"] = float(_floats(rest, 1, path, num, "length", name)[0])
        elif key == "axis":
            bone["axis"] = _floats(rest, 3, path, num, "axis", name) * to_rad
            bone["axis_order"] = rest[3].upper() if len(rest) > 3 else ""
            if sorted(bone["axis_order"]) != ["X", "Y", "Z"]:
                msg = f"axis needs 3 angles and an order such as XYZ, found {' '.join(rest)!r}"
                raise _error(path, num, msg, name)
        elif key == "dof":
            bone["dof"] = tuple(t.lower() for t in rest)
            if set(bone["dof"]) - {"rx", "ry", "rz"} or len(set(rest)) != len(rest):
                msg = f"dof must be distinct rx, ry, rz (no tx/ty/tz/l), found {' '.join(rest)!r}"
                raise _error(path, num, msg, name)
    for need in ("name", "direction", "length", "axis"):
        if need not in bone:
            raise _error(path, start, f"bone block has no '{need}' line", name)
    if bone["limits"] and len(bone["limits"]) != len(bone["dof"]):
        msg = f"{len(bone['dof'])} dof but {len(bone['limits'])} limits"
        raise _error(path, start, msg, name)
    norm = float(np.linalg.norm(bone["direction"]))
    if not norm > 0:
        raise _error(path, start, "direction is the zero vector", name)
    c = _compose(bone["axis_order"], bone["axis"][None])[0]
    return AsfBone(
        bone["id"], bone["name"], "", bone["direction"] / norm, bone["length"], bone["axis"],
        bone["axis_order"], c, bone["dof"], tuple(bone["limits"]),
    )  # fmt: skip


def _parse_root(info: dict[str, tuple[int, list[str]]], path: Path, to_rad: float) -> AsfRoot:
    """The ``:root`` section (defaults: order TX TY TZ RX RY RZ, axis XYZ, zero offsets)."""
    num, order_tok = info.get("order", (0, list(_ROOT_CHANNELS)))
    order = tuple(t.lower() for t in order_tok)
    if set(order) - set(_ROOT_CHANNELS) or len(set(order)) != len(order):
        raise _error(path, num, f"root order must be distinct TX TY TZ RX RY RZ, found {order}")
    num, axis_tok = info.get("axis", (0, ["XYZ"]))
    axis = axis_tok[0].upper() if axis_tok else ""
    if sorted(axis) != ["X", "Y", "Z"]:
        raise _error(path, num, f"root axis must be an order such as XYZ, found {axis!r}")
    num, tok = info.get("position", (0, ["0", "0", "0"]))
    position = _floats(tok, 3, path, num, "root position", "root")
    num, tok = info.get("orientation", (0, ["0", "0", "0"]))
    orientation = _floats(tok, 3, path, num, "root orientation", "root") * to_rad
    return AsfRoot(order, axis, position, orientation, _compose(axis, orientation[None])[0])


def read_asf(path: str | Path) -> AsfSkeleton:
    """Read an Acclaim skeleton file (``.asf``).

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    AsfSkeleton
        Units, root and bones (parent, unit direction (3,), length, axis frame C (3, 3), dof).

    Raises
    ------
    MocapError
        Naming file, line and bone: a value is not a number, a field is missing, a bone in
        ``:hierarchy`` has no bonedata, or a bone has no parent, two, or no path to the root.

    References
    ----------
    .. [1] M. Schafer, "Acclaim Skeleton File Definition V1.10", 1994 (see the module notes).
    """
    path = Path(path)
    units: dict = {"mass": 1.0, "length": 1.0, "angle": "deg"}
    root_info: dict[str, tuple[int, list[str]]] = {}
    blocks: list[tuple[int, _Lines]] = []
    hierarchy: _Lines = []
    section, block = None, None
    for num, tok in _lines(path):
        key = tok[0].lower()
        if key.startswith(":"):
            section = key
        elif section == ":units" and len(tok) >= 2:
            if key == "angle":
                units["angle"] = tok[1].lower()
            elif key in ("mass", "length"):
                units[key] = float(_floats(tok[1:], 1, path, num, key, None)[0])
        elif section == ":root":
            root_info[key] = (num, tok[1:])
        elif section == ":bonedata" and key == "begin":
            if block is not None:
                raise _error(path, num, f"'begin' before the 'end' of the bone at line {block[0]}")
            block = (num, [])
        elif section == ":bonedata" and key == "end":
            if block is None:
                raise _error(path, num, "'end' without 'begin' in :bonedata")
            blocks.append(block)
            block = None
        elif section == ":bonedata" and block is not None:
            block[1].append((num, tok))
        elif section == ":hierarchy" and key not in ("begin", "end"):
            hierarchy.append((num, tok))
    if block is not None:
        raise _error(path, block[0], "bone 'begin' without 'end' in :bonedata")
    if units["angle"] not in ("deg", "rad"):
        raise _error(path, None, f"angle unit must be deg or rad, found {units['angle']!r}")
    if not units["length"] > 0:
        raise _error(path, None, f"length unit must be positive, found {units['length']}")
    to_rad = math.pi / 180.0 if units["angle"] == "deg" else 1.0
    root = _parse_root(root_info, path, to_rad)

    raw: dict[str, AsfBone] = {}
    starts: dict[str, int] = {}
    for start, lines in blocks:
        b = _parse_bone(lines, path, to_rad, start)
        if b.name in raw or b.name == "root":
            raise _error(path, start, f"bone {b.name!r} is defined twice (or named root)", b.name)
        raw[b.name], starts[b.name] = b, start
    parents: dict[str, str] = {}
    for num, tok in hierarchy:
        for name in tok:
            if name != "root" and name not in raw:
                msg = f"bone {name!r} is in :hierarchy but has no :bonedata entry"
                raise _error(path, num, msg, name)
        for child in tok[1:]:
            if child in parents:
                msg = f"bone {child!r} has two parents, {parents[child]!r} and {tok[0]!r}"
                raise _error(path, num, msg, child)
            parents[child] = tok[0]
    for name in raw:
        if name not in parents:
            raise _error(path, starts[name], f"bone {name!r} has no parent in :hierarchy", name)
    bones = {name: replace(b, parent=parents[name]) for name, b in raw.items()}
    skeleton = AsfSkeleton(path, units["mass"], units["length"], units["angle"], root, bones)
    unreached = sorted(set(bones) - set(skeleton.topological_order()))
    if unreached:
        msg = f"bones not connected to the root (a cycle in :hierarchy?): {unreached}"
        raise _error(path, None, msg, unreached[0])
    return skeleton


def read_amc(path: str | Path, skeleton: AsfSkeleton) -> AmcMotion:
    """Read an Acclaim motion file (``.amc``) against its skeleton.

    Parameters
    ----------
    path : str or Path
        ``:FULLY-SPECIFIED`` AMC file; angles ``:DEGREES`` or ``:RADIANS`` (without either
        header, the skeleton's angle unit).
    skeleton : AsfSkeleton
        The skeleton from `read_asf` that the motion belongs to.

    Returns
    -------
    AmcMotion
        Frame numbers, shape (T,), and values per bone and root, shape (T, n_dof).

    Raises
    ------
    MocapError
        Naming file, line, frame (as numbered in the file) and bone: a bone line with the wrong
        number of values or a non-finite or non-numeric value, an unknown, repeated or missing
        bone, non-consecutive frame numbers, or no frames.

    References
    ----------
    .. [1] "Acclaim ASF/AMC", UW CS 838 notes, 1999; CMU mocap database (see the module notes).
    """
    path = Path(path)
    dofs = skeleton.dofs
    required = [name for name, dof in dofs.items() if dof]
    degrees = skeleton.angle_unit == "deg"
    frames: list[int] = []
    rows: dict[str, list[list[float]]] = {name: [] for name in dofs}
    current: dict[str, list[float]] | None = None
    frame_line = 0

    def close_frame() -> None:
        if current is None:
            return
        for name in required:
            if name not in current:
                msg = f"bone {name!r} is missing from frame {frames[-1]}"
                raise _error(path, frame_line, msg, name, frames[-1])
        for name, row in rows.items():
            row.append(current.get(name, []))

    for num, tok in _lines(path):
        if tok[0].startswith(":"):
            degrees = {":DEGREES": True, ":RADIANS": False}.get(tok[0].upper(), degrees)
        elif len(tok) == 1 and tok[0].isdigit():
            close_frame()
            number = int(tok[0])
            if frames and number != frames[-1] + 1:
                msg = f"frame numbers must be consecutive: expected {frames[-1] + 1}, found"
                raise _error(path, num, f"{msg} {number}", None, number)
            frames.append(number)
            current, frame_line = {}, num
        else:
            name = tok[0]
            if current is None:
                raise _error(path, num, "bone line before the first frame number", name)
            frame = frames[-1]
            if name not in dofs:
                raise _error(path, num, f"bone {name!r} is not in the skeleton", name, frame)
            if name in current:
                raise _error(path, num, f"bone {name!r} appears twice", name, frame)
            if len(tok) - 1 != len(dofs[name]):
                msg = f"bone {name!r} (dof {' '.join(dofs[name])}) expects {len(dofs[name])} "
                raise _error(path, num, f"{msg}values, found {len(tok) - 1}", name, frame)
            try:
                current[name] = [float(t) for t in tok[1:]]
            except ValueError:
                current[name] = [math.nan]
            if not all(math.isfinite(v) for v in current[name]):
                msg = f"bone {name!r} expects finite numbers, found {' '.join(tok[1:])!r}"
                raise _error(path, num, msg, name, frame)
    close_frame()
    if not frames:
        raise _error(path, None, "no frames found (expected a line holding a frame number)")
    values = {
        name: np.asarray(r, dtype=np.float64).reshape(len(frames), len(dofs[name]))
        for name, r in rows.items()
    }
    return AmcMotion(path, skeleton, np.asarray(frames, dtype=np.int64), values, degrees)


def joint_positions(
    skeleton: AsfSkeleton, motion: AmcMotion, rate_hz: float = 120.0
) -> MocapPositions:
    """Forward kinematics: world position of the root and of every bone's end point.

    The root is at ``position + (TX, TY, TZ)`` with rotation ``C_r @ M_r @ C_r^-1``, where
    ``M_r`` composes the RX/RY/RZ channels in the root ``order`` and ``C_r`` the ``orientation``
    in the root ``axis`` order. For a bone b with parent p,
    ``R_b = R_p @ C_b @ M_b @ C_b^-1`` (``M_b`` composed in the bone's ``dof`` order) and
    ``end_b = end_p + R_b @ (direction_b * length_b)``; bones hanging off the root start at the
    root. Results are scaled to mm and rotated by `CMU_TO_WORLD` into the z-up world.
    Vectorised over frames.

    Parameters
    ----------
    skeleton : AsfSkeleton
    motion : AmcMotion
        T frames of DOF values for this skeleton (else MocapError).
    rate_hz : float, optional
        Capture rate; AMC files store none (CMU captures at 120 Hz).

    Returns
    -------
    MocapPositions
        ``names = ["root", *skeleton.bones]``, positions of shape (T, 1 + n_bones, 3) in mm.

    References
    ----------
    .. [1] "Acclaim ASF/AMC", UW CS 838 notes, 1999; Acclaim ASF V1.10 (see the module notes).
    """
    n = motion.n_frames
    for name, dof in skeleton.dofs.items():
        found = getattr(motion.values.get(name), "shape", None)
        if found != (n, len(dof)):
            msg = f"motion does not fit the skeleton: expected values ({n}, {len(dof)}), found"
            raise _error(motion.path, None, f"{msg} {found}", name)
    to_rad = math.pi / 180.0 if motion.degrees else 1.0
    scale = skeleton.mm_per_unit
    root = skeleton.root
    root_vals = motion.values["root"]
    trans = np.zeros((n, 3))
    for col, channel in enumerate(root.order):
        if channel[0] == "t":
            trans[:, "xyz".index(channel[1])] = root_vals[:, col]
    rot_cols = [col for col, channel in enumerate(root.order) if channel[0] == "r"]
    rot_axes = "".join(root.order[col][1] for col in rot_cols)
    m_root = _compose(rot_axes, root_vals[:, rot_cols] * to_rad)
    rot = {"root": root.C @ m_root @ root.C.T}
    pos = {"root": (root.position + trans) * scale}
    for name in skeleton.topological_order():
        bone = skeleton.bones[name]
        r = rot[bone.parent]
        if bone.dof:
            m = _compose("".join(d[1] for d in bone.dof), motion.values[name] * to_rad)
            r = r @ (bone.C @ m @ bone.C.T)
        rot[name] = r
        pos[name] = pos[bone.parent] + r @ (bone.direction * (bone.length * scale))
    names = ["root", *skeleton.bones]
    stacked = np.stack([pos[name] for name in names], axis=1)
    return MocapPositions(names, stacked @ CMU_TO_WORLD.T, float(rate_hz))


def resample(positions: MocapPositions, rate_hz: float = 60.0) -> MocapPositions:
    """Resample joint positions to another frame rate (e.g. the video rate).

    If ``positions.rate_hz / rate_hz`` is an integer k, output frame i is exactly input frame
    ``k * i`` (from frame 0; ``ceil(T / k)`` frames), as HumanEva-II relates video and mocap
    (video frame = mocap frame / 2). Otherwise output frame i is at time ``i / rate_hz`` after
    input frame 0 and is linearly interpolated between the input frames around that time; the
    output ends at or before the last input frame's time.

    Parameters
    ----------
    positions : MocapPositions
        Input, positions of shape (T, J, 3).
    rate_hz : float, optional
        Output rate.

    Returns
    -------
    MocapPositions
        Same names, positions of shape (T_out, J, 3), at `rate_hz`.

    References
    ----------
    .. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion
       capture dataset and baseline algorithm for evaluation of articulated human motion",
       IJCV 87(1-2), 2010.
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise InputError(f"rate_hz must be a positive number, found {rate_hz}")
    p = positions.positions
    ratio = positions.rate_hz / rate_hz
    k = round(ratio)
    if k >= 1 and abs(ratio - k) <= 1e-9 * ratio:
        return MocapPositions(list(positions.names), p[::k].copy(), float(rate_hz))
    if p.shape[0] < 2:
        return MocapPositions(list(positions.names), p.copy(), float(rate_hz))
    u = np.arange(int(math.floor((p.shape[0] - 1) / ratio + 1e-9)) + 1) * ratio
    i0 = np.minimum(np.floor(u).astype(np.int64), p.shape[0] - 2)
    w = (u - i0)[:, None, None]
    out = (1.0 - w) * p[i0] + w * p[i0 + 1]
    return MocapPositions(list(positions.names), out, float(rate_hz))


def load_cmu_clip(
    asf_path: str | Path,
    amc_path: str | Path,
    rate_hz: float = 60.0,
    capture_rate_hz: float = 120.0,
) -> MocapPositions:
    """Read a CMU ASF/AMC pair, run forward kinematics and resample to `rate_hz`.

    `rate_hz` is the output rate (default 60 Hz, the video rate), `capture_rate_hz` the AMC
    rate (CMU: 120 Hz). Returns root and bone end points in mm, z up, shape (T_out, J, 3).

    References
    ----------
    .. [1] CMU Graphics Lab Motion Capture Database, http://mocap.cs.cmu.edu/
    """
    skeleton = read_asf(asf_path)
    motion = read_amc(amc_path, skeleton)
    return resample(joint_positions(skeleton, motion, rate_hz=capture_rate_hz), rate_hz)
