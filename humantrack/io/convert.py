"""Write any sequence (ours, HumanEva's, a peer folder) in our folder format, atomically.

:func:`convert` opens the source with the reader of its layout and :func:`write_sequence` writes
``sequence.toml``, ``calibration.toml``, one video per camera (copied when the source video is
used whole and has an extension the format accepts; otherwise re-encoded as MJPG at quality 95,
or written as PNG frames with ``images=True``), background plates the same way, and the ground
truth markers (``groundtruth/joints.csv``, ``init_joints.csv``). A humantrack folder is copied
whole, every file kept (ground-truth states, shape, masks and shadows included). Everything goes
to ``DST.partial`` first, which is renamed to ``DST`` when complete (and removed on an error);
``DST`` may not equal, contain or lie inside ``SRC``.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import cv2

from humantrack.camera import write_calibration_toml
from humantrack.errors import SequenceError
from humantrack.io.humaneva import is_humaneva_subject, open_humaneva
from humantrack.io.multiview import ClippedSource
from humantrack.io.peers import open_peer_folder, peer_format
from humantrack.io.sequence import (
    VIDEO_EXTENSIONS,
    FrameSource,
    Sequence,
    frame_file_name,
    write_sequence_info,
)
from humantrack.io.tables import write_joints_csv

__all__ = ["FORMATS", "detect_format", "open_any", "write_sequence", "convert"]

FORMATS = ("auto", "humaneva", "anipose", "easymocap", "humantrack")
MJPG_QUALITY = 95


def detect_format(src: str | Path) -> str:
    """The layout of ``src``: humantrack, humaneva, easymocap or anipose.

    Raises
    ------
    SequenceError
        None of them, with what each expects.
    """
    src = Path(src)
    if (src / "sequence.toml").is_file():
        return "humantrack"
    if is_humaneva_subject(src):
        return "humaneva"
    found = peer_format(src)
    if found is not None:
        return found
    raise SequenceError(
        "cannot tell the layout: expected sequence.toml (humantrack), Image_Data/ and "
        "Calibration_Data/ (a HumanEva subject folder), intri.yml and extri.yml (EasyMocap) or "
        "a calibration TOML or Qualisys .qca.txt (anipose, Pose2Sim; for a Pose2Sim trial, in "
        "the session's calibration/ folder)",
        path=src,
    )


def open_any(src: str | Path, fmt: str = "auto", **options: Any) -> Any:
    """Open ``src`` with the reader of ``fmt`` (see :data:`FORMATS`).

    Options: ``trial``, ``cameras``, ``frames``, ``truth`` (HumanEva); ``length_unit_mm``
    (peers). Returns an object with the interface of :class:`Sequence`.
    """
    if fmt not in FORMATS:
        raise SequenceError(f"unknown format {fmt!r}; choose from {', '.join(FORMATS)}")
    fmt = detect_format(src) if fmt == "auto" else fmt
    if fmt == "humantrack":
        return Sequence(src)
    if fmt == "humaneva":
        keys = ("trial", "cameras", "frames", "truth")
        return open_humaneva(src, **{k: v for k, v in options.items() if k in keys})
    keys = ("length_unit_mm",)
    return open_peer_folder(src, fmt, **{k: v for k, v in options.items() if k in keys})


def _copy_or_encode(
    src: FrameSource | ClippedSource,
    folder: Path,
    image_folder: Path,
    camera: str,
    fps: float,
    images: bool,
) -> None:
    """Frames of one camera into ``folder/<camera>.<ext>`` or ``image_folder/<camera>/``."""
    whole = isinstance(src, FrameSource) or src.whole
    if src.kind == "video" and whole and not images and src.path.suffix.lower() in VIDEO_EXTENSIONS:
        folder.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src.path, folder / f"{camera}{src.path.suffix.lower()}")
        return
    if src.kind == "images" and whole:
        out = image_folder / camera
        out.mkdir(parents=True, exist_ok=True)
        for i, path in enumerate(src.files if isinstance(src, FrameSource) else src.source.files):
            shutil.copyfile(path, out / frame_file_name(i, path.suffix.lower()))
        return
    w, h = src.size()
    if images or w % 2 or h % 2:
        out = image_folder / camera
        out.mkdir(parents=True, exist_ok=True)
        for i, rgb in src.frames():
            cv2.imwrite(str(out / frame_file_name(i)), rgb[:, :, ::-1])
        return
    folder.mkdir(parents=True, exist_ok=True)
    writer = cv2.VideoWriter(
        str(folder / f"{camera}.avi"), cv2.VideoWriter_fourcc(*"MJPG"), fps, (w, h)
    )
    if not writer.isOpened():
        raise SequenceError("OpenCV cannot write MJPG video here", path=folder, camera=camera)
    writer.set(cv2.VIDEOWRITER_PROP_QUALITY, float(MJPG_QUALITY))
    try:
        for _, rgb in src.frames():
            writer.write(rgb[:, :, ::-1].copy())
    finally:
        writer.release()


def write_sequence(seq: Any, dst: str | Path, *, images: bool = False) -> Path:
    """Write an opened sequence (any reader's) into the folder ``dst`` (created; not atomic).

    Parameters
    ----------
    seq : Sequence or ForeignSequence
    dst : str or Path
    images : bool, default False
        Write re-encoded frames as PNG folders instead of MJPG videos (lossless).
    """
    dst = Path(dst)
    dst.mkdir(parents=True, exist_ok=True)
    write_sequence_info(dst, seq.info)
    write_calibration_toml(dst / "calibration.toml", seq.cameras)
    for cam in seq.cameras:
        src = seq.sources[cam.name]
        _copy_or_encode(src, dst / "video", dst / "images", cam.name, seq.info.fps, images)
        plate = seq.background(cam.name)
        if plate is not None and plate.n_frames > 0:
            back = dst / "background"
            _copy_or_encode(plate, back, back, cam.name, seq.info.fps, images)
    truth = seq.ground_truth_joints()
    if truth is not None:
        write_joints_csv(dst / "groundtruth" / "joints.csv", truth[1], truth[0])
        write_joints_csv(dst / "init_joints.csv", truth[1][:1], truth[0][:1])
    return dst


def convert(
    src: str | Path,
    dst: str | Path,
    fmt: str = "auto",
    *,
    images: bool = False,
    force: bool = False,
    **options: Any,
) -> Sequence:
    """Convert ``src`` (any layout of :data:`FORMATS`) into a sequence folder ``dst``.

    Written to ``dst.partial`` and renamed when complete; then opened again with
    :class:`Sequence`, which checks it, and returned.

    Raises
    ------
    SequenceError
        ``dst`` exists (without ``force``), or any reader's error on ``src``.
    """
    dst = Path(dst)
    _check_destination(Path(src), dst, force)
    seq = open_any(src, fmt, **options)
    partial = dst.with_name(dst.name + ".partial")
    if partial.exists():
        shutil.rmtree(partial)
    try:
        if isinstance(seq, Sequence):
            _copy_humantrack(seq, partial, images=images)
        else:
            write_sequence(seq, partial, images=images)
    except BaseException:
        shutil.rmtree(partial, ignore_errors=True)
        raise
    if dst.exists():
        shutil.rmtree(dst)
    partial.rename(dst)
    return Sequence(dst)


def _check_destination(src: Path, dst: Path, force: bool) -> None:
    """Refuse a ``dst`` that equals or contains ``src`` (or lies inside it), that is a file, or
    that exists without ``force``, before anything is read or written."""
    s, d = src.resolve(), dst.resolve()
    if d == s or d in s.parents:
        raise SequenceError(
            f"the destination {'is' if d == s else 'contains'} the source {s}: converting would "
            "delete it; choose another destination",
            path=dst,
        )
    if s in d.parents:
        raise SequenceError(
            f"the destination lies inside the source {s}; choose a folder outside it", path=dst
        )
    if dst.exists() and not dst.is_dir():
        raise SequenceError(
            "the destination is a file: expected a folder (or a new name)", path=dst
        )
    for parent in dst.absolute().parents:
        if parent.exists() and not parent.is_dir():
            raise SequenceError(f"the destination lies under {parent}, which is a file", path=dst)
    if dst.exists() and not force:
        raise SequenceError("already exists; pass --force to replace it", path=dst)


def _copy_humantrack(seq: Sequence, dst: Path, *, images: bool = False) -> None:
    """A humantrack folder copied whole (every file: the ground truth's states, shape, masks and
    shadows, the studio's notes), with ``images`` its videos and plates written as PNG frames."""
    skip = ("video", "background", "images") if images else ()
    shutil.copytree(
        seq.root,
        dst,
        ignore=lambda d, names: [n for n in names if Path(d) == seq.root and n in skip],
    )
    if images:
        for cam in seq.cameras:
            _copy_or_encode(
                seq.sources[cam.name], dst / "video", dst / "images", cam.name, seq.info.fps, True
            )
            plate = seq.background(cam.name)
            if plate is not None and plate.n_frames > 0:
                back = dst / "background"
                _copy_or_encode(plate, back, back, cam.name, seq.info.fps, True)
