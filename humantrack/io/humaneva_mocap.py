"""HumanEva motion capture: the ``.mat`` marker file, the ``.mp`` actor file, the 15 markers.

HumanEva's ``Mocap_Data/<Action>_<trial>.mat`` holds ``Markers`` (frames x labels x 3, mm; a
marker the Vicon system lost is written as 0 0 0) and the C3D parameters in ``ParameterGroup``,
whose group ``POINT`` has the parameter ``LABELS``: the name of every marker column. Besides the
physical markers the columns hold the Vicon Plug-in Gait model outputs: per segment an origin
``<seg>O`` and three axis points ``<seg>P`` (proximal, the segment's z), ``<seg>A`` (anterior,
x) and ``<seg>L`` (lateral, y). ``Mocap_Data/<subject>.mp`` holds the subject's measurements as
``$Name = value`` lines.

:func:`virtual_markers` builds the 15 evaluation markers as the HumanEva toolbox's
``@body_pose`` does from its conversion of the mocap (Sigal et al. 2010, section 5): segment
frames from the model outputs, limb lengths between joint centres in the same frame, the pelvis
moved 50 mm back along its x axis and the torso axis tilted by ``atan(r / 2 / L)`` (r: half the
shoulder-marker distance less half a 14 mm marker; L: torso length), the upper arms tilted by
``atan(offset / 2 / L)`` with the subject's ``LShoulderOffset`` / ``RShoulderOffset``, and a
fixed head length of 316.103 mm. The marker definitions follow the toolbox's ``error.m``:
pelvis = torso distal end, thorax = mean(torso proximal, head proximal), head = head distal,
shoulders = upper-arm proximal, elbows = mean(upper-arm distal, lower-arm proximal), wrists =
lower-arm distal, hips = thigh proximal, knees = mean(thigh distal, shin proximal), ankles = shin
distal. Fractional mocap frames (HumanEva-I's software synchronisation) interpolate the markers
of the two neighbouring frames linearly (the toolbox interpolates the segment frames, which
differs by a second-order amount).

References
----------
.. [1] L. Sigal, A. O. Balan and M. J. Black, "HumanEva: Synchronized video and motion capture
   dataset and baseline algorithm for evaluation of articulated human motion", IJCV 87, 2010.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from humantrack.errors import InputError, MocapError

__all__ = [
    "HEAD_LENGTH_MM",
    "REQUIRED_LABELS",
    "MocapMarkers",
    "read_mocap_mat",
    "read_actor_mp",
    "virtual_markers",
    "lost_labels",
    "markers_at",
]

HEAD_LENGTH_MM = 316.103
MARKER_SIZE_MM = 14.0
PELVIS_BACK_MM = 50.0

# segment frame -> (coordinate prefix, origin label)
_FRAMES = {
    "pelvis": ("PEL", "PELO"),
    "head": ("HED", "TRXO"),
    "lthigh": ("LFE", "LFEP"),
    "ltibia": ("LTI", "LFEO"),
    "rthigh": ("RFE", "RFEP"),
    "rtibia": ("RTI", "RFEO"),
    "lupper": ("LHU", "LCLO"),
    "llower": ("LRA", "LHUO"),
    "rupper": ("RHU", "RCLO"),
    "rlower": ("RRA", "RHUO"),
}
_SHOULDER_MARKERS = ("LSHO", "RSHO")
REQUIRED_LABELS: tuple[str, ...] = tuple(
    sorted(
        {f"{p}{s}" for p, _ in _FRAMES.values() for s in "OPAL"}
        | {o for _, o in _FRAMES.values()}
        | {"TRXO", "LTIO", "RTIO", "LRAO", "RRAO", *_SHOULDER_MARKERS}
    )
)
_ACTOR_KEYS = ("LShoulderOffset", "RShoulderOffset")


@dataclass
class MocapMarkers:
    """Marker trajectories of one trial.

    Attributes
    ----------
    path : Path
    labels : tuple of str
    positions : (T, M, 3) ndarray
        mm; NaN where the marker was lost (written as 0 0 0).
    """

    path: Path
    labels: tuple[str, ...]
    positions: np.ndarray

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    def column(self, label: str) -> np.ndarray:
        """(T, 3) trajectory of ``label``."""
        return self.positions[:, self.labels.index(label)]


def _text(value: Any) -> str:
    """The string inside a MATLAB char array or a cell holding one."""
    while isinstance(value, np.ndarray):
        if value.size != 1:
            if value.dtype.kind in "US":
                return "".join(str(v) for v in value.ravel())
            raise InputError("not a single string")
        value = value.ravel()[0]
    return str(value).strip()


def _field(struct: Any, name: str) -> Any:
    if hasattr(struct, name):
        return getattr(struct, name)
    if isinstance(struct, np.void) or (hasattr(struct, "dtype") and struct.dtype.names):
        return struct[name]
    raise KeyError(name)


def _labels(param_group: Any) -> list[str]:
    for group in np.atleast_1d(param_group).ravel():
        if _text(_field(group, "name")) != "POINT":
            continue
        for param in np.atleast_1d(_field(group, "Parameter")).ravel():
            if _text(_field(param, "name")) == "LABELS":
                return [_text(x) for x in np.atleast_1d(_field(param, "data")).ravel()]
    raise KeyError("POINT.LABELS")


def read_mocap_mat(path: str | Path) -> MocapMarkers:
    """Read a HumanEva ``Mocap_Data/*.mat`` file (``Markers`` and the ``POINT`` ``LABELS``).

    Raises
    ------
    MocapError
        The file cannot be read as a MATLAB file, lacks ``Markers`` or the labels, or their
        sizes disagree.
    """
    from scipy.io import loadmat  # scipy comes with scikit-image

    path = Path(path)
    if not path.is_file():
        raise MocapError("motion-capture file not found", path=path)
    try:
        data = loadmat(str(path), squeeze_me=True, struct_as_record=False)
    except (ValueError, TypeError, OSError, NotImplementedError) as exc:
        raise MocapError(f"cannot read as a MATLAB .mat file: {exc}", path=path) from None
    if "Markers" not in data:
        raise MocapError(
            f"expected a variable 'Markers' (frames x markers x 3), found "
            f"{sorted(k for k in data if not k.startswith('__'))}",
            path=path,
            field="Markers",
        )
    try:
        labels = _labels(data["ParameterGroup"])
    except (KeyError, ValueError, IndexError):
        raise MocapError(
            "expected the marker names in ParameterGroup, group 'POINT', parameter 'LABELS'",
            path=path,
            field="ParameterGroup",
        ) from None
    markers = np.asarray(data["Markers"], dtype=np.float64)
    if markers.ndim == 2 and markers.shape[1] == 3:  # one frame, squeezed
        markers = markers[None]
    if markers.ndim != 3 or markers.shape[2] != 3 or markers.shape[1] != len(labels):
        raise MocapError(
            f"expected Markers of shape (frames, {len(labels)}, 3) for the {len(labels)} labels, "
            f"found {markers.shape}",
            path=path,
            field="Markers",
        )
    lost = np.all(markers == 0.0, axis=2)
    markers[lost] = np.nan
    return MocapMarkers(path, tuple(labels), markers)


def read_actor_mp(path: str | Path) -> dict[str, float]:
    """Read a HumanEva actor file (``$Name = value`` per line) as a dict.

    Raises
    ------
    MocapError
        The file is missing, or lacks ``LShoulderOffset`` / ``RShoulderOffset``.
    """
    path = Path(path)
    if not path.is_file():
        raise MocapError(
            "actor measurements not found (expected Mocap_Data/<subject>.mp with $Name = value "
            "lines)",
            path=path,
        )
    out: dict[str, float] = {}
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        m = re.match(r"\s*\$?(\w+)\s*=\s*([-+0-9.eE]+)", line)
        if m:
            try:
                out[m.group(1)] = float(m.group(2))
            except ValueError:
                continue
    missing = [k for k in _ACTOR_KEYS if k not in out]
    if missing:
        raise MocapError(
            f"missing {', '.join(missing)} (mm; the toolbox tilts the upper arms by them)",
            path=path,
            field=missing[0],
        )
    return out


def _rot_y(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros((*np.shape(angle), 3, 3))
    out[..., 0, 0], out[..., 0, 2], out[..., 1, 1] = c, s, 1.0
    out[..., 2, 0], out[..., 2, 2] = -s, c
    return out


def _frame(mocap: MocapMarkers, prefix: str) -> tuple[np.ndarray, np.ndarray]:
    """(T, 3, 3) rotations (columns x, y, z in the world) and a (T,) validity mask."""
    o = mocap.column(prefix + "O")
    axes = []
    for s in "ALP":  # x anterior, y lateral, z proximal
        v = mocap.column(prefix + s) - o
        axes.append(v / np.linalg.norm(v, axis=1, keepdims=True))
    R = np.stack(axes, axis=2)
    u, _, vt = np.linalg.svd(np.nan_to_num(R))
    nearest = u @ vt
    ok = np.all(np.isfinite(R), axis=(1, 2)) & (np.abs(R - nearest).max(axis=(1, 2)) < 1e-3)
    return nearest, ok


def _dist(mocap: MocapMarkers, a: str, b: str) -> np.ndarray:
    return np.linalg.norm(mocap.column(a) - mocap.column(b), axis=1)


def virtual_markers(mocap: MocapMarkers, actor: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """The 15 HumanEva markers of every mocap frame (see the module notes).

    Parameters
    ----------
    mocap : MocapMarkers
    actor : dict
        From :func:`read_actor_mp`.

    Returns
    -------
    markers : (T, 15, 3) ndarray
        In :data:`humantrack.body.layout.MARKER_NAMES` order, mm; NaN where invalid.
    valid : (T,) ndarray of bool
        Frames whose markers were all seen and whose segment frames are orthonormal.

    Raises
    ------
    MocapError
        Labels the conversion needs are missing from the file (naming them).
    """
    missing = [label for label in REQUIRED_LABELS if label not in mocap.labels]
    if missing:
        raise MocapError(
            f"missing marker(s) {', '.join(missing)}: the 15 HumanEva markers are built from the "
            f"Plug-in Gait outputs ({', '.join(REQUIRED_LABELS)})",
            path=mocap.path,
            field=missing[0],
        )
    T = mocap.n_frames
    R, valid = {}, np.ones(T, dtype=bool)
    for name, (prefix, _) in _FRAMES.items():
        R[name], ok = _frame(mocap, prefix)
        valid &= ok
    O = {name: mocap.column(origin) for name, (_, origin) in _FRAMES.items()}  # noqa: E741
    torso = _dist(mocap, "TRXO", "PELO")
    lengths = {
        "lthigh": _dist(mocap, "LFEP", "LFEO"),
        "ltibia": _dist(mocap, "LFEO", "LTIO"),
        "rthigh": _dist(mocap, "RFEP", "RFEO"),
        "rtibia": _dist(mocap, "RFEO", "RTIO"),
        "lupper": _dist(mocap, "LCLO", "LHUO"),
        "llower": _dist(mocap, "LHUO", "LRAO"),
        "rupper": _dist(mocap, "RCLO", "RHUO"),
        "rlower": _dist(mocap, "RHUO", "RRAO"),
    }
    shoulders = _dist(mocap, *_SHOULDER_MARKERS)
    seen = np.isfinite(shoulders)
    radius = np.mean(shoulders[seen]) / 2 - MARKER_SIZE_MM / 2 if seen.any() else np.nan

    def along(name: str, local: np.ndarray) -> np.ndarray:
        return np.einsum("tij,tj->ti", R[name], local)

    def zvec(length: np.ndarray) -> np.ndarray:
        return np.stack([np.zeros_like(length), np.zeros_like(length), length], axis=1)

    pelvis = O["pelvis"] + along("pelvis", np.tile([-PELVIS_BACK_MM, 0.0, 0.0], (T, 1)))
    tilt = np.arctan2(radius / 2, torso)
    torso_top = pelvis + np.einsum("tij,tjk,tk->ti", R["pelvis"], _rot_y(tilt), zvec(torso))
    head_top = O["head"] + along("head", zvec(np.full(T, HEAD_LENGTH_MM)))
    out = {
        "pelvis": pelvis,
        "thorax": (torso_top + O["head"]) / 2,
        "head": head_top,
    }
    for side, s in (("l", "L"), ("r", "R")):
        upper, lower = f"{side}upper", f"{side}lower"
        phi = np.arctan2(actor[f"{s}ShoulderOffset"] / 2, lengths[upper])
        down_u = zvec(-lengths[upper])
        elbow_end = O[upper] + np.einsum("tij,tjk,tk->ti", R[upper], _rot_y(-phi), down_u)
        elbow_start = elbow_end + (O[lower] - (O[upper] + along(upper, down_u)))
        wrist = elbow_start + np.einsum(
            "tij,tjk,tk->ti", R[lower], _rot_y(phi), zvec(-lengths[lower])
        )
        thigh, tibia = f"{side}thigh", f"{side}tibia"
        knee_end = O[thigh] + along(thigh, zvec(-lengths[thigh]))  # Ry(pi): distal is -z
        out[f"shoulder_{side}"] = O[upper]
        out[f"elbow_{side}"] = (elbow_end + elbow_start) / 2
        out[f"wrist_{side}"] = wrist
        out[f"hip_{side}"] = O[thigh]
        out[f"knee_{side}"] = (knee_end + O[tibia]) / 2
        out[f"ankle_{side}"] = O[tibia] + along(tibia, zvec(-lengths[tibia]))
    from humantrack.body.layout import MARKER_NAMES

    markers = np.stack([out[m] for m in MARKER_NAMES], axis=1)
    valid &= np.all(np.isfinite(markers), axis=(1, 2))
    markers[~valid] = np.nan
    return markers, valid


def lost_labels(mocap: MocapMarkers, frame: int) -> list[str]:
    """The required labels lost (NaN) at mocap frame ``frame``."""
    row = mocap.positions[frame]
    return [
        label
        for label in REQUIRED_LABELS
        if not np.all(np.isfinite(row[mocap.labels.index(label)]))
    ]


def markers_at(
    markers: np.ndarray, valid: np.ndarray, frames: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Markers at (possibly fractional) mocap frames, interpolated linearly.

    Returns
    -------
    (N, 15, 3) ndarray and (N,) bool validity (both neighbouring frames valid, and the next frame
    exists, as the toolbox requires).
    """
    frames = np.asarray(frames, dtype=np.float64)
    lo = np.floor(frames).astype(np.int64)
    hi = lo + 1
    ok = (lo >= 0) & (hi < len(markers))
    lo_c, hi_c = np.clip(lo, 0, len(markers) - 1), np.clip(hi, 0, len(markers) - 1)
    ok &= valid[lo_c] & valid[hi_c]
    a = (frames - lo)[:, None, None]
    out = (1 - a) * markers[lo_c] + a * markers[hi_c]
    out[~ok] = np.nan
    return out, ok
