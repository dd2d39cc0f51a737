"""Record a run's joints beside a peer's keypoints (``humantrack evaluate --reference``).

One ``.rrd`` beside the run (``reference.rrd``), on the ``frame`` timeline, in world mm with z
up. Given the run's application and recording ids it joins the run's ``track.rrd`` as one
recording (``rerun track.rrd reference.rrd``). Entities:

``world/reference/peer``
    The peer's keypoints taken to our markers: points and bones (markers without counterpart
    are left out, and so are their bones).
``world/reference/peer_keypoints``
    Every keypoint of the peer, as read.
``world/reference/run``
    The run's joints (``joints.csv``), points and bones, so the file stands alone.
``world/<cam>/image/reference/peer``
    The peer's bones projected into each view with the project's lens model (when cameras are
    given).
``metrics/reference/raw_mm``, ``metrics/reference/offset_removed_mm``
    The agreement per frame (mean over markers).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr

from humantrack.body.layout import SKELETON_EDGES
from humantrack.camera import Camera

__all__ = ["record_reference"]

_PEER_COLOR = (230, 60, 220)
_RUN_COLOR = (250, 60, 60)


def _skeleton(rec: rr.RecordingStream, entity: str, markers: np.ndarray, color) -> None:
    seen = np.all(np.isfinite(markers), axis=1)
    edges = [e for e in SKELETON_EDGES if seen[e[0]] and seen[e[1]]]
    rec.log(f"{entity}/markers", rr.Points3D(markers[seen], radii=15.0, colors=color))
    strips = [markers[list(e)] for e in edges]
    rec.log(f"{entity}/bones", rr.LineStrips3D(strips, radii=8.0, colors=color))


def record_reference(
    path: str | Path,
    frames: np.ndarray,
    run_joints: np.ndarray,
    peer_markers: np.ndarray,
    peer_keypoints: np.ndarray,
    per_frame: tuple[np.ndarray, np.ndarray],
    *,
    cameras: Sequence[Camera] = (),
    application_id: str = "humantrack-track",
    recording_id: str | None = None,
) -> Path:
    """Write the comparison recording (see the module notes).

    Parameters
    ----------
    path : str or Path
        The ``.rrd`` to write (replaced).
    frames : (T,) ndarray of int
    run_joints, peer_markers : (T, 15, 3) ndarray
        World mm; NaN where missing.
    peer_keypoints : (T, K, 3) ndarray
        The peer's keypoints as read, world mm.
    per_frame : tuple of two (T,) ndarray
        Raw and offset-removed agreement per frame, mm.
    cameras : sequence of Camera
        Views to project the peer's bones into.
    application_id, recording_id : str
        The run recording's ids, to open both as one recording.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(application_id, recording_id=recording_id)
    rec.save(str(path))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    edges = np.asarray(SKELETON_EDGES)
    for t, frame in enumerate(frames):
        rec.set_time("frame", sequence=int(frame))
        _skeleton(rec, "world/reference/peer", peer_markers[t], _PEER_COLOR)
        _skeleton(rec, "world/reference/run", run_joints[t], _RUN_COLOR)
        points = peer_keypoints[t][np.all(np.isfinite(peer_keypoints[t]), axis=1)]
        rec.log("world/reference/peer_keypoints", rr.Points3D(points, radii=10.0))
        for name, value in zip(("raw_mm", "offset_removed_mm"), per_frame, strict=True):
            if np.isfinite(value[t]):
                rec.log(f"metrics/reference/{name}", rr.Scalars([float(value[t])]))
        seen = np.all(np.isfinite(peer_markers[t]), axis=1)
        shown = [e for e in edges if seen[e[0]] and seen[e[1]]]
        if not shown:
            continue
        for cam in cameras:
            uv, depth = cam.project(
                peer_markers[t][np.array(shown)].reshape(-1, 3), return_depth=True
            )
            if np.all(depth > 0):
                rec.log(
                    f"world/{cam.name}/image/reference/peer",
                    rr.LineStrips2D(uv.reshape(-1, 2, 2), radii=1.5, colors=_PEER_COLOR),
                )
    rec.flush()
    rec.disconnect()
    return path
