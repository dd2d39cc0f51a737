"""Find the frames of a peer folder and pair them with the calibration's cameras.

Frames are looked for in ``videos-raw/``, ``videos/``, ``video/``, ``images/`` or the folder
itself (the first that holds any): one video (``.avi .mp4 .mkv .mov``) or image folder per
camera. A source belongs to a camera when its name without extension is the camera's name, or
ends with it after ``cam``, ``-`` or ``_`` (anipose's ``vid-camA.avi`` for camera ``A``).

When the names do not pair every camera with one source (Pose2Sim's demo names its cameras
``cam_01 ...`` and its videos ``cam01.mp4 ...``) and there are as many sources as cameras, they
are paired in sorted order, as Pose2Sim does: the cameras sorted by name against the sources
sorted by file name, numbers compared as numbers (``cam2`` before ``cam10``). The pairing must
agree with every pair the names did make; it is logged as a warning, camera by camera.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

from humantrack.errors import SequenceError
from humantrack.io.sequence import IMAGE_EXTENSIONS, VIDEO_EXTENSIONS
from humantrack.progress import LOGGER_NAME

__all__ = [
    "FRAME_DIRS",
    "frame_candidates",
    "match_sources",
    "natural_key",
    "pair_sources",
    "pairing_note",
]

FRAME_DIRS = ("videos-raw", "videos", "video", "images", ".")
BY_NAME = "by name"
BY_ORDER = "sorted order"

log = logging.getLogger(LOGGER_NAME)


def natural_key(text: str) -> list[tuple[int, int | str]]:
    """Sort key comparing the runs of digits of ``text`` as numbers (``a2 < a10``)."""
    parts = re.split(r"(\d+)", text.lower())
    return [(1, int(p)) if p.isdigit() else (0, p) for p in parts if p]


def frame_candidates(folder: Path) -> list[Path]:
    """The videos and image folders of the first of :data:`FRAME_DIRS` that holds any."""
    for sub in FRAME_DIRS:
        d = folder / sub if sub != "." else folder
        if not d.is_dir():
            continue
        out = []
        for p in sorted(d.iterdir()):
            if p.is_file() and p.suffix.lower() in VIDEO_EXTENSIONS:
                out.append(p)
            elif p.is_dir() and any(
                q.suffix.lower() in IMAGE_EXTENSIONS for q in p.iterdir() if q.is_file()
            ):
                out.append(p)
        if out:
            return out
    return []


def _matches(stem: str, name: str) -> bool:
    if stem == name:
        return True
    return re.search(rf"(cam|[-_ ]){re.escape(name)}$", stem, flags=re.IGNORECASE) is not None


def _no_frames(folder: Path) -> SequenceError:
    trials = sorted(
        p.name
        for p in (folder.iterdir() if folder.is_dir() else [])
        if p.is_dir() and any((p / d).is_dir() for d in FRAME_DIRS[:-1])
    )
    hint = (
        f"; this looks like a session folder: convert one of its trials ({', '.join(trials)})"
        if trials
        else ""
    )
    return SequenceError(
        f"no videos or image folders in {', '.join(FRAME_DIRS)}{hint}", path=folder
    )


def _by_name(folder: Path, names: list[str], candidates: list[Path]) -> dict[str, Path]:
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
    return found


def _in_sorted_order(
    names: list[str], candidates: list[Path], named: dict[str, Path]
) -> dict[str, Path] | None:
    if len(candidates) != len(names):
        return None
    cams = sorted(names, key=natural_key)
    sources = sorted(candidates, key=lambda p: natural_key(p.name))
    paired = dict(zip(cams, sources, strict=True))
    if any(paired[n] != p for n, p in named.items()):
        return None
    return {n: paired[n] for n in names}


def pairing_note(where: dict[str, Path], how: str) -> str:
    """``"by name: A = vid-camA.avi, ..."``: how the cameras got their frames."""
    return f"{how}: " + ", ".join(f"{c} = {p.name}" for c, p in where.items())


def pair_sources(folder: Path, names: list[str]) -> tuple[dict[str, Path], str]:
    """Pair each camera with its video or image folder under ``folder`` (see the module notes).

    Parameters
    ----------
    folder : Path
    names : list of str
        The calibration's cameras, in its order.

    Returns
    -------
    where : dict of str to Path
        Camera name -> its frames, in the order of ``names``.
    how : str
        ``"by name"`` or ``"sorted order"``.

    Raises
    ------
    SequenceError
        No frames (with the trial folders when ``folder`` looks like a Pose2Sim session), a
        camera matches several sources, or the names leave a source or camera unpaired and the
        counts differ (or sorted order contradicts a pair the names made): naming the source or
        camera and the calibration's cameras.
    """
    candidates = frame_candidates(folder)
    if not candidates:
        raise _no_frames(folder)
    named = _by_name(folder, names, candidates)
    unused = [p for p in candidates if p not in named.values()]
    missing = [n for n in names if n not in named]
    if not unused and not missing:
        log.info("frames paired with the cameras %s", pairing_note(named, BY_NAME))
        return named, BY_NAME
    ordered = _in_sorted_order(names, candidates, named)
    if ordered is not None:
        log.warning(
            "the frame sources' names do not match the cameras' (%s); paired them in sorted "
            "order, as Pose2Sim does: %s",
            ", ".join(names),
            ", ".join(f"camera {c} <- {p.name}" for c, p in ordered.items()),
        )
        return ordered, BY_ORDER
    if unused:
        raise SequenceError(
            f"{unused[0].name} matches no camera of the calibration (cameras: "
            f"{', '.join(names)}): the calibration is missing this camera, or rename the file to "
            "the camera's name",
            path=unused[0],
        )
    raise SequenceError(
        f"no video or image folder for camera {missing[0]} (expected e.g. "
        f"videos/{missing[0]}.avi or images/{missing[0]}/)",
        path=folder,
        camera=missing[0],
    )


def match_sources(folder: Path, names: list[str]) -> dict[str, Path]:
    """Map each camera name to its video or image folder (:func:`pair_sources` without how)."""
    return pair_sources(folder, names)[0]
