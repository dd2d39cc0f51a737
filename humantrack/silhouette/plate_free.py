"""A background for sequences without plates that stays clean while the person stands still.

The temporal median of the frames (:func:`~humantrack.silhouette.background.median_background`)
is the background wherever the person covers a pixel in fewer than half of the frames. Where a
person stands nearly still for most of a capture the median *is* the person (their torso goes
missing from the silhouette, and a frame where they stand elsewhere shows a ghost), and where
their shadow lies most of the time the median is the shadow. Leaving the foreground out and
taking the median again cannot undo that on its own: a foreground found against that median
does not contain the still person. :func:`plate_free_background` therefore works in four steps
on S frames spread over the whole sequence:

1. **Median and exposure.** Per pixel and channel the median and MAD of the frames; then each
   frame's per-channel gain against it (:mod:`~humantrack.silhouette.exposure`) and the median
   again over the frames brought to one exposure.
2. **Where the person went.** The improved chain's eq. 5 foreground, small components removed
   (person and shadow), of every frame against that median. Pixels never in it are *certain*;
   the others are *candidates*.
3. **Relabelling** (kernel ``_relabel``). The background behind the person continues the
   background around them. For each candidate the reference colours are the median at the
   first 4 certain pixels farther than ``plate_free_margin`` from every candidate along each of
   16 rays (a thin still part of the person is never a candidate, and is no reference). A
   colour's distance to them is the median over the rays of its smallest largest-channel
   difference to a reference of the ray: it must continue the background in most directions.
   A frame's sample *passes* when its distance is at most ``tau``, and of the passing samples
   only the *lit group* counts: samples darker than ``ShadowConfig.epsilon`` times the
   brightness that 10 % of them (at least 2) reach are dropped, as a shadow only darkens. A
   candidate whose median does not pass takes the median of its lit passing samples; one whose
   median passes takes it only when the median is a shadow of it (darker by more than
   ``epsilon``). A candidate whose median and samples all fail is unknown. ``tau`` is measured
   on the sequence: the 99th percentile, over certain pixels farther than the candidates'
   median distance ``d`` to the certain pixels, of one sample's distance to references taken
   from ``d`` pixels out (what a background sample scores when its surroundings are that far).
4. **Rounds** (``plate_free_rounds``). Per frame the improved chain's foreground against the
   current model (its eq. 5 stage, small components removed: person and shadow), or the
   caller's ``explained`` mask, grown by ``plate_free_margin`` pixels, is left out; the median
   and MAD of the frames kept are the new model (kernel ``_masked_median``; with ``explained``
   masks, which hold no shadow, of the lit group of the frames kept).

A pixel left out in every frame of the last round, or unknown after step 3, is **unknown**: the
person never uncovered it in the frames used. The model there keeps its last value, which is not
an estimate of the background; :class:`PlateFreeBackground` reports the mask and its share.

Choices not fixed by the sources: the 16 rays of 4 references, the median over rays, the 99th
percentile and the 10 % of the lit group (see the plate-free section of ``docs/results.md`` for the
measurements).

References
----------
.. [1] V. Reddy, C. Sanderson and B. C. Lovell, "A low-complexity algorithm for static
   background estimation from cluttered image sequences in surveillance contexts", EURASIP
   Journal on Image and Video Processing, 2011 (background continuity picks the samples).
.. [2] R. Cucchiara, C. Grana, M. Piccardi and A. Prati, "Detecting moving objects, ghosts and
   shadows in video streams", IEEE TPAMI 25(10), 2003 (ghosts; shadows darken).
.. [3] P. J. Rousseeuw and C. Croux, "Alternatives to the median absolute deviation", JASA
   88(424), 1993.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from humantrack import checks
from humantrack.errors import InputError
from humantrack.settings import check as check_settings
from humantrack.silhouette import _plate_free_kernels
from humantrack.silhouette.background import (
    MAD_TO_SIGMA,
    BackgroundModel,
    foreground_frames,
    median_background,
)
from humantrack.silhouette.chain import ViewBackground
from humantrack.silhouette.cleanup import cleanup
from humantrack.silhouette.config import WITHOUT_PLATES, BackgroundConfig, SilhouetteConfig
from humantrack.silhouette.exposure import apply_gains, frame_gains, measuring_grid

__all__ = [
    "METHODS",
    "PlateFreeBackground",
    "sample_indices",
    "gather_frames",
    "masked_median",
    "plate_free_background",
    "background_without_plates",
]

#: Values of ``BackgroundConfig.without_plates``.
METHODS = WITHOUT_PLATES
#: ``progress(label, done, total)``, as :class:`humantrack.progress.Progress` takes it.
ProgressFn = Callable[[str, int, int], None]
#: Share of the passing or kept samples a brightness must reach to set the lit group's floor.
LIT_SUPPORT = 0.1
#: Percentile of the certain pixels' reference distances that sets ``tau``.
TAU_PERCENTILE = 99.0
#: Every this-many-th certain pixel measures a reference distance.
_CALIBRATION_STRIDE = 7


@dataclass(frozen=True, eq=False)
class PlateFreeBackground:
    """A camera's background estimated from its own frames, and what the estimate knows.

    Attributes
    ----------
    model : BackgroundModel
        One Gaussian per pixel (K = 1).
    unknown : (H, W) ndarray of bool
        Pixels the person never uncovered in the frames used (see the module notes).
    method : str
        ``"masked median"`` or ``"temporal median"``.
    frames : int
        Number of frames S the estimate used.
    gains : (S, 3) ndarray of float64
        Per-channel exposure gain of every frame against the median (ones when not normalised).
    relabelled : (H, W) ndarray of bool
        Pixels whose median step 3 replaced (all False for the temporal median).
    left_out : tuple of float
        Per round, the mean share of each frame's pixels left out.
    tau : float
        The reference distance of step 3, 8-bit levels (NaN when not measured).
    """

    model: BackgroundModel
    unknown: np.ndarray
    method: str
    frames: int
    gains: np.ndarray
    relabelled: np.ndarray
    left_out: tuple[float, ...] = ()
    tau: float = float("nan")

    def view(self) -> ViewBackground:
        """The chains' :class:`~humantrack.silhouette.chain.ViewBackground`, unknown included."""
        return ViewBackground.from_model(self.model, self.unknown)

    def summary(self) -> str:
        """One line for a log: method, frames, shares of the image, gains."""
        if self.method == "temporal median":
            return f"temporal median of {self.frames} frames"
        rounds = ", ".join(f"{100 * s:.2f}%" for s in self.left_out) or "none"
        lo, hi = self.gains.min(), self.gains.max()
        if self.method != "masked median":  # several trials (humantrack.silhouette.other_trials)
            return (
                f"{self.method} ({self.frames} frames): {100 * self.relabelled.mean():.2f}% of "
                f"the image taken from another trial, unknown {100 * self.unknown.mean():.3f}% "
                f"of the image, exposure gains {lo:.3f}-{hi:.3f}"
            )
        return (
            f"masked median of {self.frames} frames: relabelled "
            f"{100 * self.relabelled.mean():.2f}% of the image (tau {self.tau:.1f} levels), "
            f"left out per frame in each round {rounds}, unknown {100 * self.unknown.mean():.3f}%"
            f" of the image (never uncovered), exposure gains {lo:.3f}-{hi:.3f}"
        )


def sample_indices(n_frames: int, config: BackgroundConfig) -> np.ndarray:
    """The frames a plate-free background of a sequence of ``n_frames`` frames is taken over.

    The masked median takes ``config.plate_free_frames`` frames spread evenly over the whole
    sequence (first and last included); the temporal median every ``n // median_frames``-th
    frame from the start, up to ``median_frames`` of them.

    Returns
    -------
    (S,) ndarray of int64
        Increasing frame indices.
    """
    n = checks.integer(n_frames, "n_frames", low=1)
    check_settings(config, prefix="background")
    if config.without_plates == "temporal median":
        limit = int(config.median_frames)
        return np.arange(0, n, max(n // limit, 1))[:limit]
    count = int(config.plate_free_frames)
    return np.unique(np.rint(np.linspace(0, n - 1, min(count, n))).astype(np.int64))


def gather_frames(frames: Iterable[np.ndarray], indices: np.ndarray) -> np.ndarray:
    """Stack the frames at ``indices`` of a stream (read up to the last index, not further).

    Parameters
    ----------
    frames : iterable of (H, W, 3) ndarray of uint8
    indices : (S,) array of int, increasing

    Returns
    -------
    (S', H, W, 3) ndarray of uint8
        S' <= S: indices past the stream's end are missing.
    """
    wanted = set(int(i) for i in indices)
    last = max(wanted, default=-1)
    kept = []
    for i, frame in enumerate(frames):
        if i > last:
            break
        if i in wanted:
            kept.append(np.asarray(frame))
    if not kept:
        raise InputError("frames: none of the sampled frames were found (empty stream?)")
    return _check_stack(np.stack(kept))


def _check_stack(frames: object) -> np.ndarray:
    arr = np.asarray(frames)
    if arr.ndim != 4 or arr.shape[3] != 3:
        raise InputError(f"frames: expected an array (S, H, W, 3), got shape {arr.shape}")
    if arr.dtype != np.uint8:
        raise InputError(f"frames: expected dtype uint8, got {arr.dtype}")
    if arr.shape[0] < 1:
        raise InputError("frames: expected at least one frame, got none")
    return np.ascontiguousarray(arr)


def masked_median(
    frames: np.ndarray, keep: np.ndarray, epsilon: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Median and MAD per pixel and channel over the frames kept at each pixel.

    Parameters
    ----------
    frames : (S, H, W, 3) ndarray of uint8
    keep : (S, H, W) ndarray of bool
        Which frames count at each pixel.
    epsilon : float
        With ``epsilon > 0`` only the lit group of the kept frames counts: frames darker
        (largest channel) than ``epsilon`` times the brightness that 10 % of the kept frames,
        at least 2, reach are left out too (a shadow only darkens). 0 keeps every kept frame.

    Returns
    -------
    medians, mads : (H, W, 3) ndarray of float32
        NaN where no frame is kept.
    counts : (H, W) ndarray of int32
        Frames kept per pixel (before the lit group).

    References
    ----------
    Rousseeuw and Croux, JASA 1993 (MAD); Cucchiara et al., IEEE TPAMI 2003 (shadows darken).
    """
    stack = _check_stack(frames)
    keep = np.asarray(keep)
    if keep.shape != stack.shape[:3] or keep.dtype != np.bool_:
        raise InputError(
            f"keep: expected a bool array of shape {stack.shape[:3]}, got {keep.dtype} {keep.shape}"
        )
    if not 0.0 <= float(epsilon) <= 1.0:
        raise InputError(f"epsilon: expected a number in [0, 1], got {epsilon!r}")
    size = stack.shape[1:3]
    medians = np.empty((*size, 3), np.float32)
    mads = np.empty((*size, 3), np.float32)
    counts = np.empty(size, np.int32)
    _plate_free_kernels._masked_median(
        stack, np.ascontiguousarray(keep), float(epsilon), LIT_SUPPORT, medians, mads, counts
    )
    return medians, mads, counts


def _masked_median_where_left_out(
    stack: np.ndarray, keep: np.ndarray, plain: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``masked_median(stack, keep)``, computed only at the pixels some frame is left out at.

    Where ``keep`` holds every frame the result is ``plain``, the (medians, MADs) of every
    frame; the other pixels go through the kernel as one 1 x n image (per pixel the same
    computation), so the result is the same bit for bit.
    """
    at = np.nonzero(~keep.all(axis=0))
    medians, mads = plain[0].copy(), plain[1].copy()
    counts = np.full(keep.shape[1:], keep.shape[0], np.int32)
    if at[0].size:
        part = masked_median(stack[:, at[0], at[1]][:, None], keep[:, at[0], at[1]][:, None])
        medians[at], mads[at], counts[at] = part[0][0], part[1][0], part[2][0]
    return medians, mads, counts


def _model(medians: np.ndarray, mads: np.ndarray, floor: float) -> BackgroundModel:
    var = np.maximum((MAD_TO_SIGMA * mads.astype(np.float64)) ** 2, floor)
    return BackgroundModel(
        medians[None].astype(np.float32), var[None].astype(np.float32), "masked median"
    )


def _disk(radius: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))


def _grown(mask: np.ndarray, margin: int) -> np.ndarray:
    if margin == 0:
        return mask
    return cv2.dilate(mask.view(np.uint8), _disk(margin)).view(bool)


def _relabel(
    stack: np.ndarray, medians: np.ndarray, touched: np.ndarray, margin: int, epsilon: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Step 3: (new medians, new MADs or NaN, replaced mask, unknown mask, tau)."""
    # References only farther than the margin from the touched pixels: a thin still part of
    # the person beside them is never touched, and is no background.
    certain = cv2.distanceTransform((~touched).view(np.uint8), cv2.DIST_L2, 3) > margin
    size = touched.shape
    empty = np.zeros(size, bool)
    nothing = (medians, np.full_like(medians, np.nan), empty, empty, float("nan"))
    if not certain.any() or not touched.any():
        return nothing
    reach = cv2.distanceTransform(touched.view(np.uint8), cv2.DIST_L2, 3)
    start = max(float(np.median(reach[touched])), 1.0)
    colours = medians.astype(np.float64)
    calib = np.empty(size, np.float64)
    # Measured away from the touched pixels, as far as the candidates are from their references.
    away = cv2.distanceTransform((~touched).view(np.uint8), cv2.DIST_L2, 3) > start
    _plate_free_kernels._reference_distances(
        stack, away, certain, colours, start, _CALIBRATION_STRIDE, calib
    )
    measured = calib[np.isfinite(calib)]
    if measured.size == 0:
        return nothing
    tau = float(np.percentile(measured, TAU_PERCENTILE))
    new = np.empty((*size, 3), np.float32)
    new_mads = np.empty((*size, 3), np.float32)
    passed = np.empty(size, np.int32)
    distance = np.empty(size, np.float64)
    _plate_free_kernels._relabel(
        stack, touched, certain, colours, tau, epsilon, LIT_SUPPORT, new, new_mads, passed, distance
    )
    # The median does not continue the background: the person is in it. Or it is a shadow
    # of the lit samples: the person's shadow lies there most of the time.
    unlike = touched & ~(distance <= tau)
    with np.errstate(invalid="ignore"):
        shadowed = medians.max(axis=2) < epsilon * new.max(axis=2)
    replaced = touched & (passed > 0) & (unlike | shadowed)
    out = medians.copy()
    out[replaced] = new[replaced]
    mads = np.full_like(medians, np.nan)
    mads[replaced] = new_mads[replaced]
    unlike &= ~replaced
    return out, mads, replaced, unlike, tau


def plate_free_background(
    frames: np.ndarray,
    config: SilhouetteConfig,
    *,
    explained: np.ndarray | None = None,
    progress: ProgressFn | None = None,
    label: str = "background",
) -> PlateFreeBackground:
    """A camera's background from S of its frames, the person left out (see module notes).

    Parameters
    ----------
    frames : (S, H, W, 3) ndarray of uint8
        RGB frames spread over the whole sequence (:func:`sample_indices`).
    config : SilhouetteConfig
        Uses ``background`` (``min_variance``, ``log10_delta_improved``, ``plate_free_rounds``,
        ``plate_free_margin``, ``normalise_exposure``), ``shadow.epsilon`` and ``cleanup``.
    explained : (S, H, W) ndarray of bool, optional
        Per frame, where the person is known to be (e.g. the tracked body drawn into the view):
        left out in the rounds instead of the chain's foreground, grown by the same margin.
    progress : callable, optional
        ``progress(label, done, total)`` after every frame of every pass over the S frames
        (exposure, the pixels touched, each round) and after the relabelling.
    label : str
        The label ``progress`` is called with (the camera's name, for example).

    Returns
    -------
    PlateFreeBackground
        ``model.source = "masked median"``.

    Raises
    ------
    InputError
        If ``frames`` is not (S, H, W, 3) uint8, ``explained`` not (S, H, W) bool, or a
        setting is out of range (``explained`` also needs ``plate_free_rounds >= 1``).

    References
    ----------
    Reddy, Sanderson and Lovell, EURASIP JIVP 2011; Cucchiara et al., IEEE TPAMI 2003; the
    eq. 5 test and the improved chain of Liu et al., ISCAS 2013, section 2.2.
    """
    stack = _check_stack(frames)
    bc = config.background
    check_settings(config, prefix="silhouette")
    rounds = int(bc.plate_free_rounds)
    margin = int(bc.plate_free_margin)
    if explained is not None:
        explained = np.asarray(explained)
        if explained.shape != stack.shape[:3] or explained.dtype != np.bool_:
            raise InputError(
                f"explained: expected a bool array of shape {stack.shape[:3]} (one mask per "
                f"frame), got {explained.dtype} {explained.shape}"
            )
        if rounds == 0:
            raise InputError(
                "explained masks are used in the rounds; got plate_free_rounds = 0",
                field="background.plate_free_rounds",
            )
    floor = float(bc.min_variance)
    epsilon = float(config.shadow.epsilon)
    n_frames = int(stack.shape[0])
    total = n_frames * (2 + rounds) + 1
    done = 0

    def step() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(label, done, total)

    everything = np.ones(stack.shape[:3], bool)
    gains = np.ones((n_frames, 3))
    if bc.normalise_exposure:
        # The gains read the first median only on their measuring grid: it is taken there.
        grid = np.stack([measuring_grid(f) for f in stack])
        grid_medians, grid_mads, _ = masked_median(grid, np.ones(grid.shape[:3], bool))
        sigma = np.maximum(MAD_TO_SIGMA * grid_mads, np.sqrt(floor))
        gains = frame_gains(stack, grid_medians, sigma)
        normalised = np.empty_like(stack)
        for t, f in enumerate(stack):
            normalised[t] = apply_gains(f, gains[t])
            step()
        stack = normalised
    else:
        done += n_frames
    medians, mads, _ = masked_median(stack, everything)
    plain = medians, mads  # the median of every frame: a round's where it keeps every frame
    model = _model(medians, mads, floor)
    delta = bc.log10_delta_improved
    touched = np.zeros(stack.shape[1:3], bool)
    # Every frame's eq. 5 foreground in one launch, kept for the rounds.
    raw = foreground_frames(stack, model, delta)
    for fg in raw:
        touched |= cleanup(fg, config.cleanup)
        step()
    medians, new_mads, relabelled, unknown, tau = _relabel(stack, medians, touched, margin, epsilon)
    step()
    mads = np.where(np.isnan(new_mads), mads, new_mads)
    # The chain's foreground holds the cast shadow, a body mask does not: with explained masks
    # the lit group stands in for leaving the shadow out.
    round_epsilon = 0.0 if explained is None else epsilon
    left_out = []
    never = np.zeros_like(unknown)
    changed = relabelled  # the pixels whose model differs from the one ``raw`` was taken with
    for _ in range(rounds):
        current = _model(medians, mads, floor)
        keep = np.empty(stack.shape[:3], bool)
        at = np.nonzero(changed)
        if explained is None and at[0].size:
            # eq. 5 again only where the model changed, as S images of 1 x n pixels (the
            # same kernel, pixel by pixel, so the masks equal a pass over the whole frames).
            part = BackgroundModel(
                current.means[:, at[0], at[1]][:, None],
                current.variances[:, at[0], at[1]][:, None],
                current.source,
            )
            raw[:, at[0], at[1]] = foreground_frames(stack[:, at[0], at[1]][:, None], part, delta)[
                :, 0
            ]
        for t in range(n_frames):
            out = explained[t] if explained is not None else cleanup(raw[t], config.cleanup)
            keep[t] = ~_grown(out, margin)
            step()
        left_out.append(float(1.0 - keep.mean()))
        if round_epsilon == 0.0:
            new, new_mads, counts = _masked_median_where_left_out(stack, keep, plain)
        else:
            new, new_mads, counts = masked_median(stack, keep, round_epsilon)
        never = counts == 0
        old = medians, mads
        medians = np.where(never[..., None], medians, new)
        mads = np.where(never[..., None], mads, new_mads)
        # ``raw`` now holds this round's foregrounds; the next round's model differs from this
        # one where a median or MAD changed.
        changed = ((medians != old[0]) | (mads != old[1])).any(axis=2)
    return PlateFreeBackground(
        model=_model(medians, mads, floor),
        unknown=unknown | never,
        method="masked median",
        frames=int(stack.shape[0]),
        gains=gains,
        relabelled=relabelled,
        left_out=tuple(left_out),
        tau=tau,
    )


def background_without_plates(
    frames: np.ndarray,
    config: SilhouetteConfig,
    *,
    explained: np.ndarray | None = None,
    progress: ProgressFn | None = None,
    label: str = "background",
) -> PlateFreeBackground:
    """The background ``config.background.without_plates`` asks for, from sampled frames.

    ``"masked median"``: :func:`plate_free_background`. ``"temporal median"``: the plain
    :func:`~humantrack.silhouette.background.median_background` of all ``frames`` (nothing
    unknown; ``explained`` must then be None).

    Parameters
    ----------
    frames : (S, H, W, 3) ndarray of uint8
        The frames at :func:`sample_indices` of the sequence.
    config : SilhouetteConfig
    explained : (S, H, W) ndarray of bool, optional
    progress : callable, optional
        ``progress(label, done, total)`` (:func:`plate_free_background`; the temporal median
        reports once, when done).
    label : str

    Returns
    -------
    PlateFreeBackground

    Raises
    ------
    InputError
        As :func:`plate_free_background`; ``explained`` with the temporal median.
    """
    check_settings(config, prefix="silhouette")
    method = config.background.without_plates
    if method == "masked median":
        return plate_free_background(
            frames, config, explained=explained, progress=progress, label=label
        )
    if explained is not None:
        raise InputError(
            "explained masks need the masked median; got without_plates = 'temporal median'",
            field="background.without_plates",
        )
    stack = _check_stack(frames)
    bc = dataclasses.replace(config.background, median_frames=int(stack.shape[0]))
    model = median_background(stack, bc)
    if progress is not None:
        progress(label, 1, 1)
    size = stack.shape[1:3]
    return PlateFreeBackground(
        model=model,
        unknown=np.zeros(size, bool),
        method=method,
        frames=int(stack.shape[0]),
        gains=np.ones((stack.shape[0], 3)),
        relabelled=np.zeros(size, bool),
    )
