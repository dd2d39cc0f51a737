"""A camera's background from several trials of one session, for captures without plates.

A lab films several trials with the same cameras in the same room, and the person rarely stands
in the same place in all of them: a static pose in one spot, a balance on a treadmill in
another. Where the person stood still for most of one trial, that trial's own plate-free
background (:mod:`humantrack.silhouette.plate_free`) holds the person, and every other trial
shows the room there. :func:`combine_trials` therefore takes, per pixel, the candidate that the
trials agree is the room:

1. **Candidates.** Each trial's own plate-free background (mean and variance), brought to the
   tracked trial's exposure by a per-channel gain measured on the whole image
   (:func:`~humantrack.silhouette.exposure.exposure_gains`). A trial's candidate is void where
   that trial reports the pixel unknown.
2. **Support.** Candidate ``j`` is *seen* in trial ``k`` at a pixel when at least
   ``SUPPORT_SHARE`` of trial ``k``'s frames match it: every channel within ``3 sigma_j``
   (clipped to ``MATCH_LEVELS``) of the candidate, the frame brought to the same exposure.
3. **Choice.** The candidate seen in the most trials wins: a still person is seen only in
   the trial they stood still in, the room behind them in every trial that left it bare, the
   tracked one included when the person walked in or stepped aside for a few frames. A tie
   that the tracked trial's own candidate is part of keeps it, so the result is never a guess
   against the tracked trial's own evidence: a person who stood still through the whole of
   the tracked trial and of only one other is a tie, and stays as the tracked trial alone
   gives it. The room itself may differ between trials (a box moved): each trial then sees
   only its own candidate, and the tracked trial's wins. Other ties go to the candidate
   matched by the most frames in all.
4. **Unknown.** A pixel no candidate is seen at in any trial is unknown.

The tracked trial's model is kept wherever its own candidate wins, so with no other trial the
result is its own plate-free background, unchanged.

Choices not fixed by the sources: ``SUPPORT_SHARE``, ``MATCH_LEVELS`` and the tie rule (see the
plate-free section of ``docs/results.md`` for the measurements).

References
----------
.. [1] V. Reddy, C. Sanderson and B. C. Lovell, "A low-complexity algorithm for static
   background estimation from cluttered image sequences in surveillance contexts", EURASIP
   Journal on Image and Video Processing, 2011 (the background is what stays stable longest).
.. [2] R. Cucchiara, C. Grana, M. Piccardi and A. Prati, "Detecting moving objects, ghosts and
   shadows in video streams", IEEE TPAMI 25(10), 2003 (ghosts of objects that were still).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from humantrack.errors import InputError
from humantrack.silhouette import _other_trials_kernels
from humantrack.silhouette.background import BackgroundModel
from humantrack.silhouette.exposure import exposure_gains, gain_table
from humantrack.silhouette.plate_free import PlateFreeBackground

__all__ = ["SUPPORT_SHARE", "MATCH_LEVELS", "TrialFrames", "trial_support", "combine_trials"]

#: Share of a trial's frames that must match a candidate for the trial to see it.
SUPPORT_SHARE = 0.05
#: The match tolerance ``3 sigma`` of a candidate is clipped to this range, 8-bit levels.
MATCH_LEVELS = (8.0, 32.0)
#: Keeps a candidate's variance positive after the exposure gain (levels squared).
_VARIANCE_FLOOR = 1e-3


@dataclass(frozen=True, eq=False)
class TrialFrames:
    """One trial of a camera: its plate-free background and the frames it was taken over.

    Attributes
    ----------
    background : PlateFreeBackground
        The trial's own estimate (:func:`~humantrack.silhouette.plate_free.plate_free_background`).
    frames : (S, H, W, 3) ndarray of uint8
        The RGB frames it was estimated from, as read (its ``gains`` bring them to its model).
    name : str
        The trial, for messages.
    """

    background: PlateFreeBackground
    frames: np.ndarray
    name: str = "trial"


def _check(trials: Sequence[TrialFrames]) -> tuple[int, int]:
    if not trials:
        raise InputError("trials: expected at least one trial, got none")
    size = trials[0].background.unknown.shape
    for t in trials:
        frames = np.asarray(t.frames)
        if frames.ndim != 4 or frames.shape[1:] != (*size, 3) or frames.dtype != np.uint8:
            raise InputError(
                f"trial {t.name}: expected uint8 frames of shape (S, {size[0]}, {size[1]}, 3) "
                f"like the first trial, got {frames.dtype} {frames.shape}"
            )
        if t.background.unknown.shape != size:
            raise InputError(
                f"trial {t.name}: background of size {t.background.unknown.shape}, expected {size}"
            )
        if len(t.background.gains) != len(frames):
            raise InputError(
                f"trial {t.name}: {len(t.background.gains)} exposure gains for {len(frames)} frames"
            )
    return size


def trial_support(
    frames: np.ndarray, gains: np.ndarray, candidate: np.ndarray, tolerance: np.ndarray
) -> np.ndarray:
    """Share of a trial's frames that match a candidate background at every pixel.

    Parameters
    ----------
    frames : (S, H, W, 3) ndarray of uint8
        The trial's frames, as read.
    gains : (S, 3) ndarray of float
        Per frame, the per-channel gain that brings it to the candidate's exposure (the frame
        is divided by it).
    candidate : (H, W, 3) ndarray of float
        Background colours, 8-bit levels.
    tolerance : (H, W) ndarray of float
        Largest channel difference of a match, levels.

    Returns
    -------
    (H, W) ndarray of float64
        In [0, 1].

    Notes
    -----
    Counted by the kernel ``_match_counts`` (:mod:`humantrack.silhouette._other_trials_kernels`)
    with the frames' :func:`~humantrack.silhouette.exposure.gain_table`, as
    ``np.abs(apply_gains(frame, g) - candidate).max(axis=2) <= tolerance`` in float32 would.
    """
    frames = np.ascontiguousarray(frames)
    gains = np.asarray(gains, np.float64)
    if frames.ndim != 4 or frames.shape[3] != 3 or frames.dtype != np.uint8:
        raise InputError(f"frames: expected uint8 (S, H, W, 3), got {frames.dtype} {frames.shape}")
    size = frames.shape[1:3]
    ref = np.ascontiguousarray(candidate, np.float32)
    tol = np.ascontiguousarray(tolerance, np.float32)
    if gains.shape != (len(frames), 3) or ref.shape != (*size, 3) or tol.shape != size:
        raise InputError(
            f"trial_support: frames {frames.shape}, gains {gains.shape}, candidate {ref.shape} "
            f"and tolerance {tol.shape} do not agree"
        )
    if not (np.all(np.isfinite(gains)) and np.all(gains > 0)):
        raise InputError("gains: expected finite numbers > 0")
    luts = np.ascontiguousarray(np.stack([gain_table(g) for g in gains]).reshape(-1, 256, 3))
    count = np.empty(size, np.int32)
    _other_trials_kernels._match_counts(frames, luts, ref, tol, count)
    return count / max(len(frames), 1)


def combine_trials(
    trials: Sequence[TrialFrames], share: float = SUPPORT_SHARE
) -> PlateFreeBackground:
    """The tracked trial's background, with what the other trials show of the room.

    Implements steps 1-4 of the module notes.

    Parameters
    ----------
    trials : sequence of TrialFrames
        The tracked trial first, then the others of the same camera; all of one size.
    share : float
        ``SUPPORT_SHARE``, in (0, 1].

    Returns
    -------
    PlateFreeBackground
        ``method`` is ``"masked median of N trials"`` when other trials are given;
        ``relabelled`` marks the pixels another trial's candidate won.

    Raises
    ------
    InputError
        If there is no trial, the trials differ in size, or ``share`` is out of range.
    """
    _check(trials)
    if not 0.0 < float(share) <= 1.0:
        raise InputError(f"share: expected a number in (0, 1], got {share!r}")
    own = trials[0].background
    if len(trials) == 1:
        return own
    target = own.model.means[0].astype(np.float64)
    target_sigma = np.sqrt(own.model.variances[0].astype(np.float64))
    means, variances, relative = [], [], []
    for t in trials:
        m = t.background.model.means[0].astype(np.float64)
        valid = ~(t.background.unknown | own.unknown)
        g = np.ones(3)
        if t is not trials[0]:
            level = np.clip(np.rint(m), 0, 255).astype(np.uint8)
            g = exposure_gains(level, target, target_sigma, valid)
        relative.append(g)
        means.append(m / g)
        variances.append(t.background.model.variances[0].astype(np.float64) / g**2)
    n = len(trials)
    size = own.unknown.shape
    seen_in = np.zeros((n, *size), np.int32)
    matched = np.zeros((n, *size), np.float64)
    lo, hi = MATCH_LEVELS
    for j in range(n):
        tol = np.clip(3.0 * np.sqrt(variances[j].max(axis=2)), lo, hi)
        for k, t in enumerate(trials):
            # Frame of trial k -> its own model (its gains) -> the target (relative[k]).
            gains = np.asarray(t.background.gains, np.float64) * relative[k]
            s = trial_support(t.frames, gains, means[j], tol)
            seen_in[j] += s >= share
            matched[j] += s * len(t.frames)
        void = trials[j].background.unknown
        seen_in[j][void] = -1
        matched[j][void] = -1.0
    # Lexicographic: trials first, then frames (matched < number of all frames + 1); the
    # tracked trial's own candidate wins every tie it is part of.
    total = sum(len(t.frames) for t in trials) + 1.0
    score = seen_in * total + matched
    best = np.argmax(score, axis=0)
    own_ties = seen_in[0] >= np.take_along_axis(seen_in, best[None], axis=0)[0]
    best[own_ties] = 0
    unknown = np.take_along_axis(seen_in, best[None], axis=0)[0] <= 0
    chosen_mean = np.take_along_axis(np.stack(means), best[None, ..., None], axis=0)[0]
    chosen_var = np.take_along_axis(np.stack(variances), best[None, ..., None], axis=0)[0]
    mean = np.where((best == 0)[..., None], target, chosen_mean)
    var = np.where((best == 0)[..., None], own.model.variances[0], chosen_var)
    model = BackgroundModel(
        mean[None].astype(np.float32),
        np.maximum(var, _VARIANCE_FLOOR)[None].astype(np.float32),
        "masked median",
    )
    return PlateFreeBackground(
        model=model,
        unknown=unknown,
        method=f"masked median of {n} trials",
        frames=sum(len(t.frames) for t in trials),
        gains=own.gains,
        relabelled=(best != 0) & ~unknown,
        left_out=own.left_out,
        tau=own.tau,
    )
