"""Read the folders peers' users already have: per-camera videos or image folders with an
anipose / Pose2Sim / FreeMoCap calibration TOML or a Qualisys ``.qca.txt``, or EasyMocap's
``intri.yml`` / ``extri.yml``.

Layouts looked for (docs/other-layouts.md):

* calibration: ``calibration.toml``, else in ``calibration/``, the folder itself or, for a
  Pose2Sim trial inside its session, the parent's ``calibration/`` (the first of these holding
  one): a single ``*.toml`` (anipose, Pose2Sim ``Calib_*.toml``; never ``config.toml``, their
  settings), else a single Qualisys ``*.qca.txt`` (:func:`humantrack.camera.read_qca`; when
  both are there the TOML is used, as Pose2Sim triangulates with it); or ``intri.yml`` +
  ``extri.yml`` (EasyMocap, OpenCV
  FileStorage YAML: ``K_<cam>``, ``dist_<cam>``, ``R_<cam>`` Rodrigues or ``Rot_<cam>``,
  ``T_<cam>``);
* frames: one video or image folder per camera, paired with the cameras by name or else in
  sorted order (:mod:`humantrack.io.peer_frames`);
* sizes: frames up to 15 pixels narrower or shorter than calibrated are taken as cropped on the
  right and bottom (:func:`humantrack.io.multiview.fit_sizes`), with a warning.

Lengths: ``length_unit_mm`` gives the TOML's translation unit (1 for mm, 1000 for metres); with
``"auto"``, translations are taken as metres when every camera lies within 100 units of the
others (a rig 2-10 m across), and as millimetres otherwise; a ``.qca.txt`` is always mm. The
choice, the pairing and any size notes are recorded in the sequence's ``[source]``.
"""

from __future__ import annotations

import logging
from itertools import combinations
from pathlib import Path

import cv2
import numpy as np

from humantrack.camera import Camera, read_calibration_toml, read_qca, rodrigues_to_matrix
from humantrack.errors import CalibrationError, SequenceError
from humantrack.io.multiview import ForeignSequence, check_frame_counts, fit_sizes
from humantrack.io.peer_frames import match_sources, pair_sources, pairing_note
from humantrack.io.sequence import FrameSource, SequenceInfo
from humantrack.progress import LOGGER_NAME

__all__ = [
    "AUTO_METRES_BELOW",
    "QCA_SUFFIXES",
    "read_easymocap_calibration",
    "find_calibration",
    "match_sources",
    "open_peer_folder",
    "peer_format",
]

AUTO_METRES_BELOW = 100.0
#: File names read as Qualisys calibration exports.
QCA_SUFFIXES = (".qca.txt", ".qca")

#: TOML files that are never a calibration: ours, and the settings of anipose and Pose2Sim
#: (``config.toml`` beside the sessions, ``Config.toml`` in Pose2Sim's sessions and trials).
_NOT_CALIBRATION = ("sequence.toml", "config.toml")

log = logging.getLogger(LOGGER_NAME)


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


def _calibration_files(where: Path) -> tuple[list[Path], list[Path]]:
    """The TOML and Qualisys calibration files directly in ``where``."""
    if not where.is_dir():
        return [], []
    tomls = [p for p in sorted(where.glob("*.toml")) if p.name.lower() not in _NOT_CALIBRATION]
    qcas = [p for p in sorted(where.iterdir()) if p.is_file() and _is_qca(p)]
    return tomls, qcas


def _is_qca(path: Path) -> bool:
    return path.name.lower().endswith(QCA_SUFFIXES)


def _one_of(found: list[Path], where: Path) -> Path | None:
    if len(found) > 1:
        raise CalibrationError(
            f"several calibration files, keep one: {', '.join(p.name for p in found)}",
            path=where,
        )
    return found[0] if found else None


def find_calibration(folder: Path) -> Path:
    """The calibration of a peer folder (see the module notes): a TOML, else a Qualisys
    ``.qca.txt``, in the folder, its ``calibration/``, or its parent's ``calibration/`` (a
    Pose2Sim trial inside its session)."""
    if (folder / "calibration.toml").is_file():
        return folder / "calibration.toml"
    for where in (folder / "calibration", folder, folder.parent / "calibration"):
        tomls, qcas = _calibration_files(where)
        chosen = _one_of(tomls, where) or _one_of(qcas, where)
        if chosen is not None:
            if tomls and qcas:
                log.info(
                    "calibration %s chosen over %s (Pose2Sim triangulates with its TOML)",
                    chosen.name,
                    ", ".join(p.name for p in qcas),
                )
            return chosen
    raise CalibrationError(
        "no calibration: expected calibration.toml, calibration/*.toml or calibration/*.qca.txt "
        "(here or, for a Pose2Sim trial, in the session folder above), or intri.yml and extri.yml",
        path=folder,
    )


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
    """Open a peer folder (anipose / Pose2Sim / FreeMoCap TOML, a Qualisys ``.qca.txt``, or
    EasyMocap YAML) as a sequence.

    Cameras whose frames are a little smaller than calibrated get the frames' size (see the
    module notes); ``info.source`` records the calibration file, the length unit
    (``length_unit``, ``length_unit_mm``), how frames were paired with cameras (``pairing``)
    and any size changes (``sizes``).

    Parameters
    ----------
    folder : str or Path
    fmt : {"auto", "anipose", "easymocap"}
    length_unit_mm : float or "auto"
        The TOML's translation unit in mm, or ``"auto"`` (see the module notes); a
        ``.qca.txt`` is always mm (another value than 1 is refused).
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
        where, how = pair_sources(folder, names)
        sizes = {n: FrameSource(p, n).size() for n, p in where.items()}
        cams = read_easymocap_calibration(intri, extri, sizes, length_unit_mm=1.0)
        calib = extri
    elif fmt == "anipose":
        calib = find_calibration(folder)
        if _is_qca(calib):
            cams = read_qca(calib)
        else:
            cams = read_calibration_toml(calib)
        where, how = pair_sources(folder, [c.name for c in cams])
    else:
        raise SequenceError(
            "not a known layout: expected calibration.toml (anipose, Pose2Sim), or intri.yml "
            "and extri.yml (EasyMocap)",
            path=folder,
        )
    unit, unit_note = _length_unit(cams, calib, length_unit_mm)
    cams = _with_unit(cams, unit)
    sizes = {c.name: FrameSource(where[c.name], c.name).size() for c in cams}
    cams, size_notes = fit_sizes(cams, sizes, where)
    sources = {c.name: FrameSource(where[c.name], c.name, tuple(c.size)) for c in cams}
    n = check_frame_counts(
        {c: s.n_frames for c, s in sources.items()}, {c: s.path for c, s in sources.items()}
    )
    if any(s.kind == "video" for s in sources.values()):
        cap = cv2.VideoCapture(str(next(s.path for s in sources.values() if s.kind == "video")))
        fps = cap.get(cv2.CAP_PROP_FPS) or fps
        cap.release()
    source = {
        "format": fmt,
        "calibration": str(calib),
        "length_unit": unit_note,
        "length_unit_mm": unit,
        "pairing": pairing_note(where, how),
    }
    if size_notes:
        source["sizes"] = "; ".join(size_notes)
    info = SequenceInfo(name or folder.name, float(fps), n, tuple(c.name for c in cams), source)
    return ForeignSequence(folder, info, cams, sources)


def _length_unit(cams: list[Camera], calib: Path, given: float | str) -> tuple[float, str]:
    """The calibration's translation unit in mm and a note on how it was chosen."""
    if _is_qca(calib):
        if given not in ("auto", 1.0):
            raise CalibrationError(
                f"a Qualisys calibration is in millimetres; a length unit of {given:g} mm "
                "does not apply to it",
                path=calib,
            )
        return 1.0, "mm (Qualisys .qca.txt)"
    if given == "auto":
        spread = _max_spread(cams)
        unit = 1000.0 if 0 < spread < AUTO_METRES_BELOW else 1.0
        return unit, f"{'m' if unit == 1000 else 'mm'} (auto: cameras at most {spread:.4g} apart)"
    return float(given), f"{float(given):g} mm per unit (given)"
