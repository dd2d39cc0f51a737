"""The motion prior of method 4 learned from the bundled motion capture (CMU subject 02).

:func:`bundled_motion_prior` learns :class:`~humantrack.tracking.motion_prior.MotionPrior` from
the retargeted walk, jog and balance clips, leaving out any named clip;
:func:`sequence_motion_prior` leaves out the clip a studio sequence was rendered from (its
``[source] mocap`` entry), so that a clip is never tracked with a prior learned from itself.
"""

from __future__ import annotations

import functools

from humantrack.datasets import CMU_CLIPS, cmu_clip_paths
from humantrack.errors import InputError
from humantrack.io.acclaim import load_cmu_clip
from humantrack.io.retarget import retarget
from humantrack.io.sequence import Sequence
from humantrack.tracking.motion_prior import MotionPrior, learn_motion_prior

__all__ = ["bundled_motion_prior", "sequence_motion_prior", "source_clip"]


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
    states = [retarget(load_cmu_clip(*cmu_clip_paths(c))).states for c in used]
    return learn_motion_prior(states, gain=gain)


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
