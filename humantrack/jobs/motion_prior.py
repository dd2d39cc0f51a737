"""The motion prior of method 4 learned from the bundled motion capture (CMU subject 02).

:func:`bundled_motion_prior` learns :class:`~humantrack.tracking.motion_prior.MotionPrior` from
the retargeted walk, jog and balance clips, leaving out any named clip. Retargeting the clips
takes tens of seconds, so their step moments are kept in ``data/motion-prior/`` (written by
:func:`write_step_moments`, ``python pipelines/motion_prior_moments.py``) and read from there
when present;
:func:`sequence_motion_prior` leaves out the clip a studio sequence was rendered from (its
``[source] mocap`` entry), so that a clip is never tracked with a prior learned from itself.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from humantrack.datasets import CMU_CLIPS, cmu_clip_paths, data_dir
from humantrack.errors import InputError
from humantrack.io.acclaim import load_cmu_clip
from humantrack.io.retarget import retarget
from humantrack.io.sequence import Sequence
from humantrack.tracking.motion_prior import MotionPrior, prior_from_moments, step_moments

__all__ = [
    "MOMENTS_FILE",
    "bundled_motion_prior",
    "clip_step_moments",
    "sequence_motion_prior",
    "source_clip",
    "write_step_moments",
]

#: The bundled clips' step moments, relative to the data folder.
MOMENTS_FILE = Path("motion-prior") / "cmu-02-step-moments.npz"


def clip_step_moments(clip: str) -> tuple[np.ndarray, int]:
    """:func:`~humantrack.tracking.motion_prior.step_moments` of a retargeted bundled clip."""
    return step_moments(retarget(load_cmu_clip(*cmu_clip_paths(clip))).states)


def write_step_moments(path: str | Path | None = None) -> Path:
    """Retarget every bundled clip and save its step moments (default ``data/`` +
    :data:`MOMENTS_FILE`): ``<clip>`` (D, D) and ``<clip>_steps`` per clip."""
    path = data_dir() / MOMENTS_FILE if path is None else Path(path)
    arrays = {}
    for clip in CMU_CLIPS:
        moment, steps = clip_step_moments(clip)
        arrays[clip], arrays[f"{clip}_steps"] = moment, np.array(steps)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)
    return path


def _moments(clip: str) -> tuple[np.ndarray, int]:
    path = data_dir() / MOMENTS_FILE
    if path.is_file():
        with np.load(path) as data:
            if clip in data:
                return data[clip], int(data[f"{clip}_steps"])
    return clip_step_moments(clip)


@functools.lru_cache(maxsize=8)
def bundled_motion_prior(leave_out: tuple[str, ...] = (), gain: float = 2.0) -> MotionPrior:
    """Motion prior from the bundled clips not in ``leave_out`` (names of
    :data:`~humantrack.datasets.CMU_CLIPS`); computed once per process and arguments."""
    unknown = [c for c in leave_out if c not in CMU_CLIPS]
    if unknown:
        raise InputError(f"unknown {unknown}; expected some of {list(CMU_CLIPS)}", field="clip")
    used = [c for c in CMU_CLIPS if c not in leave_out]
    if not used:
        raise InputError("every bundled clip is left out: nothing to learn the prior from")
    return prior_from_moments([_moments(c) for c in used], gain=gain)


def source_clip(seq: Sequence) -> str | None:
    """The bundled clip a studio sequence was rendered from, or None (real footage)."""
    mocap = str(seq.info.source.get("mocap", ""))
    for clip, stem in CMU_CLIPS.items():
        if f"{stem}.amc" in mocap:
            return clip
    return None


def sequence_motion_prior(seq: Sequence) -> MotionPrior:
    """The prior for tracking ``seq``: from every bundled clip but the one it shows."""
    clip = source_clip(seq)
    return bundled_motion_prior(() if clip is None else (clip,))
