"""Check that every video frame of an AVI file is where the file's index says it is.

When a packet of an AVI file is damaged, FFmpeg's demuxer (which OpenCV uses) loses the chunk,
resynchronises on the next one and numbers the packets it finds in order: the frames after the
damage come out early, and neither ``CAP_PROP_POS_FRAMES``, ``CAP_PROP_POS_MSEC`` nor the
packet time stamps show it. The file's own index (the ``idx1`` chunk of the RIFF AVI format,
Microsoft's "AVI RIFF File Reference") says where every frame's chunk starts, so reading the
chunk header at each indexed position tells, without decoding, whether frame k is still there.

Only the first video stream (chunk ids ``00dc`` / ``00db``) is checked. Files without an
``idx1`` index (OpenDML files over 1 GB) are not checked here.
"""

from __future__ import annotations

import mmap
import struct
from pathlib import Path

__all__ = ["avi_index_gap"]

_VIDEO_IDS = (b"00dc", b"00db")
_JPEG_START = b"\xff\xd8"


def _top_chunks(data: bytes) -> dict[bytes, tuple[int, int]]:
    """Offsets of the top-level chunks of a RIFF AVI file: id (or LIST type) -> (start of the
    chunk's data, its size)."""
    found: dict[bytes, tuple[int, int]] = {}
    off = 12
    while off + 8 <= len(data):
        cid = data[off : off + 4]
        (size,) = struct.unpack("<I", data[off + 4 : off + 8])
        if cid == b"LIST" and off + 12 <= len(data):
            found.setdefault(data[off + 8 : off + 12], (off + 8, size))
        else:
            found.setdefault(cid, (off + 8, size))
        off += 8 + size + (size & 1)
    return found


def avi_index_gap(path: str | Path) -> tuple[int, str] | None:
    """The first video frame of an AVI file whose indexed chunk is missing or damaged.

    Parameters
    ----------
    path : str or Path
        An AVI file.

    Returns
    -------
    (int, str) or None
        ``(frame, what was found)`` for the first frame whose chunk header at the indexed
        position is not the video chunk the index lists (its id or size differ), or whose
        MJPEG data does not start with a JPEG start-of-image marker; None when every indexed
        frame is in place, or the file is not a RIFF AVI with an ``idx1`` index.
    """
    with open(path, "rb") as fh:
        if Path(path).stat().st_size < 12:
            return None
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as data:
            return _first_gap(data)


def _first_gap(data) -> tuple[int, str] | None:
    if data[:4] != b"RIFF" or data[8:12] != b"AVI ":
        return None
    chunks = _top_chunks(data)
    if b"idx1" not in chunks or b"movi" not in chunks:
        return None
    movi, _ = chunks[b"movi"]
    idx_start, idx_size = chunks[b"idx1"]
    entries = [
        struct.unpack("<4sIII", data[p : p + 16])
        for p in range(idx_start, min(idx_start + idx_size, len(data)) - 15, 16)
    ]
    video = [(cid, off, size) for cid, _, off, size in entries if cid in _VIDEO_IDS]
    if not video:
        return None
    # idx1 offsets are from the 'movi' fourcc (the usual form) or from the file's start.
    base = movi if data[movi + video[0][1] : movi + video[0][1] + 4] in _VIDEO_IDS else 0
    first = base + video[0][1] + 8
    mjpeg = data[first : first + 2] == _JPEG_START
    for frame, (cid, off, size) in enumerate(video):
        at = base + off
        header = data[at : at + 8]
        if len(header) < 8:
            return frame, f"the index points past the end of the file (byte {at})"
        found_id, found_size = header[:4], struct.unpack("<I", header[4:])[0]
        if found_id != cid or found_size != size:
            return frame, (
                f"at byte {at} the index expects chunk {cid.decode('latin-1')} of {size} bytes, "
                f"found {bytes(found_id)!r} of {found_size}"
            )
        if mjpeg and size >= 2 and data[at + 8 : at + 10] != _JPEG_START:
            return frame, f"at byte {at + 8} the frame's JPEG data does not start with FF D8"
    return None
