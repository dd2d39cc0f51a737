"""Read the folders peers' users already have: per-camera videos or image folders with an
anipose / Pose2Sim / FreeMoCap calibration TOML, or EasyMocap's ``intri.yml`` / ``extri.yml``.

Layouts looked for (docs/other-layouts.md):

* calibration: ``calibration.toml``, ``calibration/*.toml`` or a single ``*.toml`` in the folder
  (anipose, Pose2Sim ``Calib_*.toml``); or ``intri.yml`` + ``extri.yml`` (EasyMocap, OpenCV
  FileStorage YAML: ``K_<cam>``, ``dist_<cam>``, ``R_<cam>`` Rodrigues or ``Rot_<cam>``,
  ``T_<cam>``);
* frames: in ``videos-raw/``, ``videos/``, ``video/``, ``images/`` or the folder itself, one
  video (``.avi .mp4 .mkv .mov``) or image folder per camera, matched to a camera by name: the
  file stem equals the name, or ends with it after ``cam``, ``-`` or ``_`` (anipose's
  ``vid-camA.avi`` for camera ``A``).

Lengths: ``length_unit_mm`` gives the file's translation unit (1 for mm, 1000 for metres); with
``"auto"``, translations are taken as metres when every camera lies within 100 units of the
others (a rig 2-10 m across), and as millimetres otherwise; the choice is recorded in the
sequence's ``[source]``.
"""

from __future__ import annotations

import re
from itertools import combinations
from pathlib import Path

import cv2
import numpy as np

from humantrack.camera import Camera, read_calibration_toml, rodrigues_to_matrix
from humantrack.errors import CalibrationError, SequenceError
from humantrack.io.multiview import ForeignSequence, check_frame_counts, check_sizes
from humantrack.io.sequence import IMAGE_EXTENSIONS, VIDEO_EXTENSIONS, FrameSource, SequenceInfo

__all__ = [
    "AUTO_METRES_BELOW",
    "read_easymocap_calibration",
    "find_calibration",
    "match_sources",
    "open_peer_folder",
    "peer_format",
]

AUTO_METRES_BELOW = 100.0
_FRAME_DIRS = ("videos-raw", "videos", "video", "images", ".")


def _node_matrix(fs: cv2.FileStorage, key: str, path: Path, camera: str) -> np.ndarray | None:
    node = fs.getNode(key)
    if node.empty() or node.isNone():
        return None
    mat = node.mat()
    if mat is None:
        raise CalibrationError(
            f"expected {key} to be an OpenCV matrix (!!opencv-matrix)",
            path=path,
            camera=camera,
            field=key,
        )
    return np.asarray(mat, dtype=np.float64)


def _open_storage(path: Path) -> cv2.FileStorage:
    if not path.is_file():
        raise CalibrationError("file not found", path=path)
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error as exc:
        raise CalibrationError(
            f"cannot be read as OpenCV FileStorage YAML: {str(exc).strip().splitlines()[-1]}",
            path=path,
        ) from None
    if not fs.isOpened():
        raise CalibrationError("cannot be read as OpenCV FileStorage YAML", path=path)
    return fs


def _names(fs: cv2.FileStorage, path: Path) -> list[str]:
    node = fs.getNode("names")
    if node.isSeq():
        return [node.at(i).string() for i in range(node.size())]
    keys = [k for k in fs.root().keys() if k.startswith("K_")]
    if not keys:
        raise CalibrationError(
            "no cameras: expected a 'names' list or K_<camera> matrices", path=path
        )
    return [k[2:] for k in keys]


def read_easymocap_calibration(
    intri: str | Path,
    extri: str | Path,
    sizes: dict[str, tuple[int, int]],
    *,
    length_unit_mm: float = 1000.0,
) -> list[Camera]:
    """Read EasyMocap's ``intri.yml`` and ``extri.yml``.

    Parameters
    ----------
    intri, extri : str or Path
    sizes : dict of str to (width, height)
        Image size per camera (the files do not store it): from the frames.
    length_unit_mm : float, default 1000
        Length of the ``T_<cam>`` unit in mm (EasyMocap writes metres).

    Raises
    ------
    CalibrationError
        A camera listed in one file is missing from the other, a matrix is missing or of the
        wrong size; the message names the file, camera and key.
    """
    intri, extri = Path(intri), Path(extri)
    fi, fe = _open_storage(intri), _open_storage(extri)
    try:
        names = _names(fi, intri)
        cams = []
        for name in names:
            K = _node_matrix(fi, f"K_{name}", intri, name)
            dist = _node_matrix(fi, f"dist_{name}", intri, name)
            if K is None or K.shape != (3, 3):
                raise CalibrationError(
                    f"expected a 3x3 matrix K_{name}, found "
                    + ("none" if K is None else f"shape {K.shape}"),
                    path=intri,
                    camera=name,
                    field=f"K_{name}",
                )
            dist = np.zeros(5) if dist is None else dist.ravel()
            if dist.size not in (4, 5):
                raise CalibrationError(
                    f"expected 4 or 5 distortion coefficients, found {dist.size}",
                    path=intri,
                    camera=name,
                    field=f"dist_{name}",
                )
            dist = np.concatenate([dist, np.zeros(5 - dist.size)])
            R = _node_matrix(fe, f"Rot_{name}", extri, name)
            if R is None:
                rvec = _node_matrix(fe, f"R_{name}", extri, name)
                if rvec is None:
                    raise CalibrationError(
                        f"camera {name} of {intri.name} has no R_{name} (or Rot_{name}) here",
                        path=extri,
                        camera=name,
                        field=f"R_{name}",
                    )
                R = rodrigues_to_matrix(rvec.ravel()) if rvec.size == 3 else rvec
            t = _node_matrix(fe, f"T_{name}", extri, name)
            if t is None or t.size != 3:
                raise CalibrationError(
                    f"expected a 3x1 translation T_{name}, found "
                    + ("none" if t is None else f"{t.size} values"),
                    path=extri,
                    camera=name,
                    field=f"T_{name}",
                )
            if name not in sizes:
                raise SequenceError(
                    f"no frames for camera {name} of the calibration", path=intri, camera=name
                )
            try:
                cams.append(Camera(name, sizes[name], K, dist, R, t.ravel() * length_unit_mm))
            except CalibrationError as e:
                raise CalibrationError(e.message, path=extri, camera=name, field=e.field) from None
        return cams
    finally:
        fi.release()
        fe.release()


def find_calibration(folder: Path) -> Path:
    """The calibration TOML of a peer folder (see the module notes)."""
    for candidate in (folder / "calibration.toml",):
        if candidate.is_file():
            return candidate
    for where in (folder / "calibration", folder):
        found = sorted(where.glob("*.toml")) if where.is_dir() else []
        found = [p for p in found if p.name != "sequence.toml"]
        if len(found) == 1:
            return found[0]
        if len(found) > 1:
            raise CalibrationError(
                f"several calibration files, keep one: {', '.join(p.name for p in found)}",
                path=where,
            )
    raise CalibrationError(
        "no calibration: expected calibration.toml, calibration/*.toml, or intri.yml and extri.yml",
        path=folder,
    )


def _candidates(folder: Path) -> list[Path]:
    out = []
    for sub in _FRAME_DIRS:
        d = folder / sub if sub != "." else folder
        if not d.is_dir():
            continue
        for p in sorted(d.iterdir()):
            if p.is_file() and p.suffix.lower() in VIDEO_EXTENSIONS:
                out.append(p)
            elif p.is_dir() and any(
                q.suffix.lower() in IMAGE_EXTENSIONS for q in p.iterdir() if q.is_file()
            ):
                out.append(p)
        if out:
            return out
    return out


def _matches(stem: str, name: str) -> bool:
    if stem == name:
        return True
    return re.search(rf"(cam|[-_ ]){re.escape(name)}$", stem, flags=re.IGNORECASE) is not None


def match_sources(folder: Path, names: list[str]) -> dict[str, Path]:
    """Map each camera name to its video or image folder under ``folder``.

    Raises
    ------
    SequenceError
        A camera has no frames or several candidates, or frames match no camera of the
        calibration (naming them and the calibration's cameras).
    """
    candidates = _candidates(folder)
    if not candidates:
        raise SequenceError(f"no videos or image folders in {', '.join(_FRAME_DIRS)}", path=folder)
    found: dict[str, Path] = {}
    for name in names:
        exact = [p for p in candidates if p.stem == name]
        hits = exact or [p for p in candidates if _matches(p.stem, name)]
        if len(hits) > 1:
            raise SequenceError(
                f"several frame sources match camera {name}: "
                f"{', '.join(p.name for p in hits)}; keep one",
                path=folder,
                camera=name,
            )
        if hits:
            found[name] = hits[0]
    unused = [p for p in candidates if p not in found.values()]
    if unused:
        raise SequenceError(
            f"{unused[0].name} matches no camera of the calibration (cameras: "
            f"{', '.join(names)}): the calibration is missing this camera, or rename the file to "
            "the camera's name",
            path=unused[0],
        )
    missing = [n for n in names if n not in found]
    if missing:
        raise SequenceError(
            f"no video or image folder for camera {missing[0]} (expected e.g. "
            f"videos/{missing[0]}.avi or images/{missing[0]}/)",
            path=folder,
            camera=missing[0],
        )
    return found


def _max_spread(cams: list[Camera]) -> float:
    return max(
        (float(np.linalg.norm(a.center - b.center)) for a, b in combinations(cams, 2)), default=0.0
    )


def _with_unit(cams: list[Camera], unit: float) -> list[Camera]:
    return [Camera(c.name, c.size, c.K, c.dist, c.R, c.t * unit) for c in cams]


def peer_format(folder: str | Path) -> str | None:
    """``"easymocap"``, ``"anipose"`` or None for a folder."""
    folder = Path(folder)
    if (folder / "intri.yml").is_file() and (folder / "extri.yml").is_file():
        return "easymocap"
    try:
        find_calibration(folder)
    except CalibrationError:
        return None
    return "anipose"


def open_peer_folder(
    folder: str | Path,
    fmt: str = "auto",
    *,
    length_unit_mm: float | str = "auto",
    fps: float = 60.0,
    name: str | None = None,
) -> ForeignSequence:
    """Open a peer folder (anipose / Pose2Sim / FreeMoCap TOML or EasyMocap YAML) as a sequence.

    Parameters
    ----------
    folder : str or Path
    fmt : {"auto", "anipose", "easymocap"}
    length_unit_mm : float or "auto"
        The calibration's translation unit in mm, or ``"auto"`` (see the module notes).
    fps : float
        Frame rate when the frames are images (videos give their own).
    name : str, optional
        Sequence name; default the folder's name.

    Raises
    ------
    CalibrationError, SequenceError
        Naming the file or camera and what was expected.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SequenceError("folder not found", path=folder)
    fmt = peer_format(folder) if fmt == "auto" else fmt
    if fmt == "easymocap":
        intri, extri = folder / "intri.yml", folder / "extri.yml"
        fs = _open_storage(intri)
        try:
            names = _names(fs, intri)
        finally:
            fs.release()
        where = match_sources(folder, names)
        sizes = {n: FrameSource(p, n).size() for n, p in where.items()}
        cams = read_easymocap_calibration(intri, extri, sizes, length_unit_mm=1.0)
        calib = extri
    elif fmt == "anipose":
        calib = find_calibration(folder)
        cams = read_calibration_toml(calib)
        where = match_sources(folder, [c.name for c in cams])
    else:
        raise SequenceError(
            "not a known layout: expected calibration.toml (anipose, Pose2Sim), or intri.yml "
            "and extri.yml (EasyMocap)",
            path=folder,
        )
    if length_unit_mm == "auto":
        spread = _max_spread(cams)
        unit = 1000.0 if 0 < spread < AUTO_METRES_BELOW else 1.0
        unit_note = f"{'m' if unit == 1000 else 'mm'} (auto: cameras at most {spread:.4g} apart)"
    else:
        unit = float(length_unit_mm)
        unit_note = f"{unit:g} mm per unit (given)"
    cams = _with_unit(cams, unit)
    sources = {c.name: FrameSource(where[c.name], c.name, tuple(c.size)) for c in cams}
    check_sizes(cams, sources)
    n = check_frame_counts(
        {c: s.n_frames for c, s in sources.items()}, {c: s.path for c, s in sources.items()}
    )
    if any(s.kind == "video" for s in sources.values()):
        cap = cv2.VideoCapture(str(next(s.path for s in sources.values() if s.kind == "video")))
        fps = cap.get(cv2.CAP_PROP_FPS) or fps
        cap.release()
    source = {"format": fmt, "calibration": str(calib), "length_unit": unit_note}
    info = SequenceInfo(name or folder.name, float(fps), n, tuple(c.name for c in cams), source)
    return ForeignSequence(folder, info, cams, sources)
