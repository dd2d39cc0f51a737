"""Sequences read from other layouts, with the interface of ``Sequence`` (io/sequence.py).

The readers of HumanEva (:mod:`humantrack.io.humaneva`) and of peers' folders
(:mod:`humantrack.io.peers`) build a :class:`ForeignSequence`: the same attributes and methods
as a sequence folder (``info``, ``cameras``, ``sources``, ``frames``, ``background``,
``init_joints``, ``ground_truth_*``), streaming frames one at a time. :func:`humantrack.io.convert`
writes one out in our folder format.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from humantrack.body.shape import BodyShape
from humantrack.camera import Camera
from humantrack.errors import InputError, SequenceError
from humantrack.io.sequence import FrameSource, SequenceInfo, StreamedViews
from humantrack.progress import LOGGER_NAME

__all__ = [
    "CODEC_BLOCK",
    "ClippedSource",
    "ForeignSequence",
    "check_frame_counts",
    "check_sizes",
    "fit_sizes",
]

#: Side of a video codec's macroblock (H.264, MPEG-4), pixels: an encoder pads the frame to a
#: multiple of it and a decoder crops the padding off, so a video and a calibration of the same
#: camera can disagree by less than one block.
CODEC_BLOCK = 16

log = logging.getLogger(LOGGER_NAME)


class ClippedSource:
    """Frames ``offset`` to ``offset + count`` of a :class:`FrameSource`, renumbered from 0.

    Parameters
    ----------
    source : FrameSource
    offset : int
        First frame of ``source`` used (frame 0 here).
    count : int
        Number of frames; ``offset + count`` must not exceed ``source.n_frames``.
    """

    def __init__(self, source: FrameSource, offset: int, count: int) -> None:
        if offset < 0 or count < 0 or offset + count > source.n_frames:
            raise SequenceError(
                f"frames {offset} to {offset + count - 1} requested, the source has "
                f"{source.n_frames}",
                path=source.path,
                camera=source.camera,
            )
        self.source = source
        self.offset = int(offset)
        self.n_frames = int(count)

    @property
    def path(self) -> Path:
        return self.source.path

    @property
    def camera(self) -> str:
        return self.source.camera

    @property
    def kind(self) -> str:
        return self.source.kind

    @property
    def whole(self) -> bool:
        """Whether every frame of the underlying source is used, from its first."""
        return self.offset == 0 and self.n_frames == self.source.n_frames

    def size(self) -> tuple[int, int]:
        """(width, height) of the frames."""
        return self.source.size()

    def check_readable(self) -> None:
        """See :meth:`FrameSource.check_readable` (checks the whole underlying source)."""
        self.source.check_readable()

    def frames(
        self, start: int = 0, stop: int | None = None, step: int = 1
    ) -> Iterator[tuple[int, np.ndarray]]:
        """Yield ``(index, rgb)`` for frames ``start``, ``start + step``, ... before ``stop``,
        renumbered (:meth:`FrameSource.frames`)."""
        stop = self.n_frames if stop is None else min(stop, self.n_frames)
        if start >= stop:
            return
        inner = self.source.frames(self.offset + start, self.offset + stop, step=step)
        try:
            for i, image in inner:
                yield i - self.offset, image
        finally:
            inner.close()

    def frames_at(self, indices) -> Iterator[tuple[int, np.ndarray]]:
        """:meth:`FrameSource.frames_at`, in this source's numbering."""
        inner = self.source.frames_at(
            self.offset + int(i) for i in indices if 0 <= int(i) < self.n_frames
        )
        try:
            for i, image in inner:
                yield i - self.offset, image
        finally:
            inner.close()


Source = FrameSource | ClippedSource


def check_sizes(cameras: list[Camera], sources: Mapping[str, Source]) -> None:
    """Check every camera's frames have its calibrated size.

    Raises
    ------
    SequenceError
        Naming the file and camera, with both sizes.
    """
    for cam in cameras:
        src = sources[cam.name]
        found = src.size()
        if tuple(found) != tuple(cam.size):
            raise _size_error(cam, found, src.path)


def _size_error(cam: Camera, found: tuple[int, int], path: Path, extra: str = "") -> SequenceError:
    return SequenceError(
        f"frames are {found[0]}x{found[1]} but the calibration says "
        f"{cam.size[0]}x{cam.size[1]}{extra}",
        path=path,
        camera=cam.name,
    )


def fit_sizes(
    cameras: list[Camera], sizes: Mapping[str, tuple[int, int]], paths: Mapping[str, Path]
) -> tuple[list[Camera], list[str]]:
    """Accept frames up to one codec block narrower or shorter than calibrated.

    A camera whose frames lack fewer than :data:`CODEC_BLOCK` columns and fewer than
    :data:`CODEC_BLOCK` rows of its calibrated size is taken to have been cropped on the right
    and at the bottom, where a decoder removes an encoder's padding: the principal point and
    focal lengths are kept, and the camera gets the frames' size. Each such camera is logged as
    a warning saying how many columns and rows are missing and where the principal point is.

    Parameters
    ----------
    cameras : list of Camera
    sizes : dict of str to (width, height)
        The frames' size per camera.
    paths : dict of str to Path
        The frames' file or folder per camera, for messages.

    Returns
    -------
    cameras : list of Camera
        With the frames' sizes.
    notes : list of str
        One sentence per camera whose size was changed.

    Raises
    ------
    SequenceError
        Frames larger than calibrated, or smaller by :data:`CODEC_BLOCK` pixels or more, naming
        the camera, its file and both sizes.
    """
    out, notes = [], []
    for cam in cameras:
        found = (int(sizes[cam.name][0]), int(sizes[cam.name][1]))
        if found == tuple(cam.size):
            out.append(cam)
            continue
        cols, rows = cam.size[0] - found[0], cam.size[1] - found[1]
        if cols < 0 or rows < 0:
            raise _size_error(cam, found, paths[cam.name], ": the frames are larger")
        if cols >= CODEC_BLOCK or rows >= CODEC_BLOCK:
            raise _size_error(
                cam,
                found,
                paths[cam.name],
                f": {cols} columns and {rows} rows are missing, and only fewer than "
                f"{CODEC_BLOCK} (one codec block, a decoder's cropping) are accepted",
            )
        missing = " and ".join(
            part
            for part, n in (
                (f"{cols} columns on the right", cols),
                (f"{rows} rows at the bottom", rows),
            )
            if n
        )
        note = (
            f"camera {cam.name}: frames are {found[0]}x{found[1]}, the calibration says "
            f"{cam.size[0]}x{cam.size[1]}; assuming the {missing} were cropped off (less than "
            f"one {CODEC_BLOCK}-pixel codec block), so the principal point stays at "
            f"({cam.K[0, 2]:.2f}, {cam.K[1, 2]:.2f}) px and the camera is used at "
            f"{found[0]}x{found[1]}"
        )
        log.warning("%s (%s)", note, paths[cam.name])
        notes.append(note)
        out.append(Camera(cam.name, found, cam.K, cam.dist, cam.R, cam.t))
    return out, notes


def check_frame_counts(counts: Mapping[str, int], paths: Mapping[str, Path]) -> int:
    """Check every camera has the same number of frames; return it.

    Raises
    ------
    SequenceError
        Naming the camera (and its file) whose count differs from the most common one, and
        listing every camera's count.
    """
    values = list(counts.values())
    if not values:
        raise SequenceError("no cameras")
    common = max(set(values), key=values.count)
    odd = [c for c, n in counts.items() if n != common]
    if odd:
        listing = ", ".join(f"{c}: {n}" for c, n in counts.items())
        raise SequenceError(
            f"the cameras' videos must have the same number of frames; found {listing} "
            f"(expected {common}, as most cameras have)",
            path=paths.get(odd[0]),
            camera=odd[0],
        )
    return common


class ForeignSequence(StreamedViews):
    """A multi-view sequence read from another layout, with the interface of ``Sequence``.

    Parameters
    ----------
    root : Path
        Where it was read from (for messages).
    info : SequenceInfo
    cameras : list of Camera
        In the order of ``info.cameras``.
    sources : dict of str to FrameSource or ClippedSource
        ``info.n_frames`` frames per camera, synchronised.
    backgrounds : dict of str to FrameSource or ClippedSource, optional
        Background plates per camera.
    truth : tuple of (T,) ndarray and (T, 15, 3) ndarray, optional
        Frame numbers 0..T-1 and the 15 markers per frame, mm.
    """

    def __init__(
        self,
        root: Path,
        info: SequenceInfo,
        cameras: list[Camera],
        sources: dict[str, Source],
        backgrounds: dict[str, Source] | None = None,
        truth: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.root = Path(root)
        self.info = info
        self.cameras = list(cameras)
        self.sources = dict(sources)
        self._backgrounds = dict(backgrounds or {})
        self._truth = truth

    def background(self, camera: str) -> Source | None:
        """The background plates of ``camera``, or None."""
        return self._backgrounds.get(camera)

    def init_joints(self) -> np.ndarray | None:
        """First-frame markers (15, 3) mm, or None without ground truth."""
        return None if self._truth is None else self._truth[1][0]

    def ground_truth_joints(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(frames (T,), joints (T, 15, 3)) or None."""
        return self._truth

    def ground_truth_states(self) -> tuple[np.ndarray, np.ndarray] | None:
        """None: other layouts carry no body-model states."""
        return None

    def ground_truth_shape(self) -> BodyShape | None:
        """None: other layouts carry no body shape."""
        return None

    def ground_truth_mask(self, camera: str, frame: int, kind: str = "masks") -> np.ndarray | None:
        """None: other layouts carry no masks."""
        if kind not in ("masks", "shadows"):
            raise InputError(f"kind: expected 'masks' or 'shadows', got {kind!r}")
        return None
