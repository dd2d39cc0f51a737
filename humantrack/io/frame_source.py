"""One camera's frames, streamed from a video file or an image folder (docs/sequence-format.md).

A :class:`FrameSource` checks every frame's size against the calibration, reduces it once to
the working size (:func:`humantrack.camera.working_size`), and checks that every video frame
comes from the position it claims, so that a damaged file can never shift a camera out of sync
silently.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from humantrack.camera import resize_frame
from humantrack.errors import InputError, SequenceError
from humantrack.io.avi_index import avi_index_gap

__all__ = ["VIDEO_EXTENSIONS", "IMAGE_EXTENSIONS", "FrameSource"]

VIDEO_EXTENSIONS = (".avi", ".mp4", ".mkv", ".mov")
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def _to_rgb(image: np.ndarray) -> np.ndarray:
    """OpenCV's BGR (or BGRA, or grey) 8-bit image as a new contiguous RGB one.

    ``cv2.cvtColor`` gives the same bytes as reversing the channel axis and copying, about
    30 times faster on a 1080 x 1920 frame (0.6 against 21 ms, docs/performance.md).
    """
    if image.ndim == 2:
        return np.repeat(image[:, :, None], 3, axis=2)
    if image.shape[2] == 4:
        return cv2.cvtColor(image, cv2.COLOR_BGRA2RGB)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


class FrameSource:
    """The frames of one camera: a video file or an image folder, streamed in order.

    Parameters
    ----------
    path : Path
        A video file or a folder of images.
    camera : str
        Camera name, for messages.
    size : tuple of int, optional
        The calibrated (width, height); when given, :meth:`frames` checks every frame has it.
    work_size : tuple of int, optional
        The (width, height) :meth:`frames` reduces every frame to, once, as it is read
        (:func:`humantrack.camera.working_size`); default the frames' own size.

    Every video frame is checked to come from the position it claims: the file's index
    (AVI, :func:`humantrack.io.avi_index.avi_index_gap`, in :meth:`check_readable`) and the
    decoder's position and time stamp after each read (in :meth:`frames`). A gap is an error
    naming the camera and the frame, never a silent shift.
    """

    def __init__(
        self,
        path: Path,
        camera: str,
        size: tuple[int, int] | None = None,
        work_size: tuple[int, int] | None = None,
    ) -> None:
        self.path = Path(path)
        self.camera = camera
        self.expected_size = None if size is None else (int(size[0]), int(size[1]))
        self.work_size = None if work_size is None else (int(work_size[0]), int(work_size[1]))
        if self.path.is_dir():
            self.kind = "images"
            self.files = sorted(
                p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS
            )
            self.n_frames = len(self.files)
        elif self.path.is_file():
            self.kind = "video"
            self.files = []
            cap = cv2.VideoCapture(str(self.path))
            if not cap.isOpened():
                raise SequenceError("cannot open the video", path=self.path, camera=camera)
            self.n_frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
            self.fps = float(cap.get(cv2.CAP_PROP_FPS))
            self._size = (
                int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
                int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)),
            )
            cap.release()
        else:
            raise SequenceError("no video file or image folder here", path=self.path, camera=camera)

    def check_readable(self) -> None:
        """Check up front, cheaply, that every frame can be read: no image file is empty; a
        video's last declared frame decodes (a truncated or damaged file fails there), and an
        AVI file's index finds every frame's chunk in place (a damaged packet that the decoder
        would skip, shifting every later frame). Frames that still fail while streaming (a
        corrupt image, a decoder that jumps) are reported then, by index.

        Raises
        ------
        SequenceError
            Naming the file, camera and frame.
        """
        if self.kind == "images":
            for i, path in enumerate(self.files):
                if path.stat().st_size == 0:
                    raise SequenceError(
                        "cannot decode the image: the file is empty",
                        path=path,
                        camera=self.camera,
                        frame=i,
                    )
            return
        if self.n_frames < 1:
            return
        if self.path.suffix.lower() == ".avi":
            gap = avi_index_gap(self.path)
            if gap is not None:
                raise SequenceError(
                    f"frame {gap[0]} is damaged: {gap[1]}; the decoder would skip it and every "
                    "later frame of this camera would be out of sync",
                    path=self.path,
                    camera=self.camera,
                    frame=gap[0],
                )
        cap = cv2.VideoCapture(str(self.path))
        try:
            last = self.n_frames - 1
            cap.set(cv2.CAP_PROP_POS_FRAMES, last)
            ok, _ = cap.read()
        finally:
            cap.release()
        if not ok:
            raise SequenceError(
                f"cannot read frame {last}, the last of the {self.n_frames} the video declares: "
                "the file is truncated or damaged",
                path=self.path,
                camera=self.camera,
                frame=last,
            )

    def size(self) -> tuple[int, int]:
        """Full (width, height) of the frames (from the first image or the video header)."""
        if self.kind == "video":
            return self._size
        if not self.files:
            raise SequenceError("the image folder is empty", path=self.path, camera=self.camera)
        first = self._read_image(0)
        return first.shape[1], first.shape[0]

    def _read_image(self, index: int) -> np.ndarray:
        path = self.files[index]
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise SequenceError(
                "cannot decode the image", path=path, camera=self.camera, frame=index
            )
        if image.dtype != np.uint8:
            raise SequenceError(
                f"expected 8-bit images, found {image.dtype}",
                path=path,
                camera=self.camera,
                frame=index,
            )
        return _to_rgb(image)

    def frames(
        self, start: int = 0, stop: int | None = None, full: bool = False, step: int = 1
    ) -> Iterator[tuple[int, np.ndarray]]:
        """Yield ``(index, rgb)`` for frames ``start`` to ``stop`` (exclusive), one at a time.

        Images are (H, W, 3) uint8 at the working size, or with ``full`` at the file's own
        size. With ``step`` > 1 only frames ``start``, ``start + step``, ... are yielded (the
        others of a video are decoded, as its codec needs, and checked, but neither converted
        nor reduced).
        """
        if step < 1:
            raise InputError(f"frames: expected step >= 1, got {step}")
        stop = self.n_frames if stop is None else min(stop, self.n_frames)
        wanted = None if step == 1 else set(range(start, stop, step))
        size = None if full else self.work_size
        decoded = self._decoded(start, stop, wanted)
        try:
            for i, image in decoded:
                yield i, self._reduced(image, size)
        finally:
            decoded.close()

    def frames_at(self, indices) -> Iterator[tuple[int, np.ndarray]]:
        """Yield ``(index, rgb)`` at the working size for the frames at ``indices`` (increasing,
        those past the last frame left out); a video's other frames up to the last index are
        decoded and checked, but neither converted nor reduced."""
        wanted = {int(i) for i in indices if 0 <= int(i) < self.n_frames}
        if not wanted:
            return
        decoded = self._decoded(min(wanted), max(wanted) + 1, wanted)
        try:
            for i, image in decoded:
                yield i, self._reduced(image, self.work_size)
        finally:
            decoded.close()

    def frame_pairs(
        self, start: int = 0, stop: int | None = None
    ) -> Iterator[tuple[int, np.ndarray, np.ndarray | None]]:
        """Yield ``(index, rgb, full)`` for frames ``start`` to ``stop`` (exclusive): each frame
        decoded once, ``rgb`` (h, w, 3) uint8 reduced to the working size from ``full``, the
        decoded (H, W, 3) uint8 image at the file's own size; ``full`` is None when the frame
        is not reduced (the working size is the file's size), ``rgb`` being that image then."""
        decoded = self._decoded(start, stop)
        try:
            for i, image in decoded:
                reduced = self._reduced(image, self.work_size)
                yield i, reduced, None if reduced is image else image
        finally:
            decoded.close()

    def _decoded(
        self, start: int, stop: int | None, wanted: set[int] | None = None
    ) -> Iterator[tuple[int, np.ndarray]]:
        """Frames ``start`` to ``stop`` (exclusive) as decoded and checked, at the file's size;
        with ``wanted``, only those frames (a video's others are grabbed: decoded, position
        checked, not converted)."""
        if start < 0 or (stop is not None and stop < 0):
            raise InputError(f"frames: expected start, stop >= 0, got {start}, {stop}")
        stop = self.n_frames if stop is None else min(stop, self.n_frames)
        if self.kind == "images":
            for i in range(start, stop):
                if wanted is None or i in wanted:
                    yield i, self._checked(self._read_image(i), i)
            return
        cap = cv2.VideoCapture(str(self.path))
        try:
            if start:
                cap.set(cv2.CAP_PROP_POS_FRAMES, start)
            offset_ms = None
            for i in range(start, stop):
                if wanted is not None and i not in wanted:
                    if not cap.grab():
                        raise self._unreadable(i)
                    offset_ms = self._check_position(cap, i, offset_ms)
                    continue
                ok, image = cap.read()
                if not ok:
                    raise self._unreadable(i)
                offset_ms = self._check_position(cap, i, offset_ms)
                yield i, self._checked(_to_rgb(image), i)
        finally:
            cap.release()

    def _unreadable(self, index: int) -> SequenceError:
        """The error for frame ``index``, which the video did not give."""
        return SequenceError(
            f"cannot read frame {index} of {self.n_frames} from the video",
            path=self.path,
            camera=self.camera,
            frame=index,
        )

    def _check_position(self, cap: cv2.VideoCapture, index: int, offset_ms: float | None) -> float:
        """Check that the frame just decoded is frame ``index``: the decoder's frame position
        is ``index + 1`` and its time stamp ``index / fps`` (after the stream's first time
        stamp, which is taken as the offset). Returns the offset, ms."""
        pos = cap.get(cv2.CAP_PROP_POS_FRAMES)
        msec = cap.get(cv2.CAP_PROP_POS_MSEC)
        where = None
        if pos > 0 and int(round(pos)) != index + 1:
            where = f"the decoder is at frame {int(round(pos)) - 1}"
        if self.fps > 0 and msec >= 0:
            dt = 1000.0 / self.fps
            if offset_ms is None:
                offset_ms = msec - index * dt
            elif abs(msec - offset_ms - index * dt) > 0.5 * dt:
                found = (msec - offset_ms) / dt
                where = f"its time stamp {msec:.1f} ms is that of frame {found:.1f}"
        if where is not None:
            raise SequenceError(
                f"frame {index} does not come from its position ({where}): the video skips or "
                "repeats frames, and this camera would be out of sync",
                path=self.path,
                camera=self.camera,
                frame=index,
            )
        return 0.0 if offset_ms is None else offset_ms

    @staticmethod
    def _reduced(image: np.ndarray, size: tuple[int, int] | None) -> np.ndarray:
        return image if size is None else resize_frame(image, size)

    def _checked(self, image: np.ndarray, index: int) -> np.ndarray:
        found = (image.shape[1], image.shape[0])
        if self.expected_size is not None and found != self.expected_size:
            raise SequenceError(
                f"frame is {found[0]}x{found[1]} but the calibration says "
                f"{self.expected_size[0]}x{self.expected_size[1]}",
                path=self.files[index] if self.kind == "images" else self.path,
                camera=self.camera,
                frame=index,
            )
        return image
