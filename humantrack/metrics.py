"""Evaluation metrics (layer 0: pure NumPy, imports nothing of humantrack).

Silhouette quality
    :func:`segmentation_scores`: pixel precision, recall and F-measure of a mask.
Shadow detection
    :func:`shadow_rates`: shadow detection rate eta and discrimination rate xi of Prati et al.
Pose
    :func:`pose_error_3d`, :func:`pose_error_2d`: the HumanEva marker errors against ground truth;
    :func:`marker_agreement`: agreement with a peer's estimate of the same markers, raw and with
    each marker's constant offset removed;
    :func:`limb_swaps`: the frames in which a leg or an arm is nearer the other side's truth.

Every score also carries its pixel counts, so a sequence's score is computed from counts summed
over frames (``from_counts``), not by averaging per-frame ratios.

References
----------
.. [1] A. Prati, I. Mikic, M. M. Trivedi and R. Cucchiara, "Detecting moving shadows:
   algorithms and evaluation", IEEE TPAMI 25(7), 2003.
.. [2] C. J. van Rijsbergen, "Information Retrieval", 2nd ed., Butterworths, 1979 (F-measure).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from humantrack.errors import InputError

__all__ = [
    "SegmentationScores",
    "segmentation_scores",
    "ShadowRates",
    "shadow_rates",
    "pose_error_3d",
    "pose_error_2d",
    "sequence_error",
    "MarkerAgreement",
    "marker_agreement",
    "LIMB_MARKERS",
    "LimbSwaps",
    "limb_swaps",
]


def _masks(**named: object) -> list[np.ndarray]:
    """Check that every argument is a bool (H, W) mask, all of one shape; return them."""
    out = []
    shape = None
    first = ""
    for name, mask in named.items():
        arr = np.asarray(mask)
        if arr.ndim != 2:
            raise InputError(f"{name}: expected a mask of shape (H, W), got shape {arr.shape}")
        if arr.dtype != np.bool_:
            raise InputError(f"{name}: expected dtype bool, got {arr.dtype}")
        if shape is None:
            shape, first = arr.shape, name
        elif arr.shape != shape:
            raise InputError(f"{name}: expected the shape of {first} {shape}, got {arr.shape}")
        out.append(arr)
    return out


def _count(mask: np.ndarray) -> int:
    return int(np.count_nonzero(mask))


# ---------------------------------------------------------------------------------------------
# Silhouettes
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SegmentationScores:
    """Pixel scores of a predicted mask against the true mask.

    Attributes
    ----------
    precision : float
        ``tp / (tp + fp)``.
    recall : float
        ``tp / (tp + fn)``.
    f_measure : float
        ``2 precision recall / (precision + recall) = 2 tp / (2 tp + fp + fn)``.
    tp, fp, fn : int
        Pixels in both masks; predicted only; true only.

    Notes
    -----
    Empty masks: when both masks are empty, precision = recall = F = 1 (perfect agreement).
    Otherwise a ratio with a zero denominator is 0: an empty prediction of a non-empty truth
    has precision 0 (and recall 0), a non-empty prediction of an empty truth has recall 0 (and
    precision 0). So F = 1 exactly when the masks are equal, and F = 0 when they share no pixel.
    """

    precision: float
    recall: float
    f_measure: float
    tp: int
    fp: int
    fn: int

    @classmethod
    def from_counts(cls, tp: int, fp: int, fn: int) -> SegmentationScores:
        """Scores from pixel counts (e.g. summed over the frames of a sequence)."""
        tp, fp, fn = int(tp), int(fp), int(fn)
        if min(tp, fp, fn) < 0:
            raise InputError(f"tp, fp, fn: expected counts >= 0, got {tp}, {fp}, {fn}")
        if tp + fp + fn == 0:
            return cls(1.0, 1.0, 1.0, 0, 0, 0)
        precision = tp / (tp + fp) if tp + fp else 0.0
        recall = tp / (tp + fn) if tp + fn else 0.0
        f_measure = 2.0 * tp / (2.0 * tp + fp + fn)
        return cls(precision, recall, f_measure, tp, fp, fn)


def segmentation_scores(predicted: np.ndarray, truth: np.ndarray) -> SegmentationScores:
    """Precision, recall and F-measure of a predicted silhouette.

    Parameters
    ----------
    predicted : (H, W) ndarray of bool
        Predicted foreground.
    truth : (H, W) ndarray of bool
        True foreground.

    Returns
    -------
    SegmentationScores
        With ``tp = |P & T|``, ``fp = |P & ~T|``, ``fn = |~P & T|``; see its Notes for empty
        masks.

    Raises
    ------
    ValueError
        If the masks are not bool (H, W) of one shape.
    """
    p, t = _masks(predicted=predicted, truth=truth)
    return SegmentationScores.from_counts(_count(p & t), _count(p & ~t), _count(~p & t))


# ---------------------------------------------------------------------------------------------
# Shadows
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ShadowRates:
    """Shadow detection rate eta and discrimination rate xi (Prati et al. 2003).

    Pixels are labelled shadow, object or background, in the prediction and in the truth (see
    :func:`shadow_rates`)::

        eta = TP_S / (TP_S + FN_S)
        xi  = TPbar_F / (TP_F + FN_F),   TPbar_F = TP_F - |true object & predicted shadow|

    Attributes
    ----------
    detection_rate : float
        eta: the fraction of true shadow pixels labelled shadow. NaN without true shadow.
    discrimination_rate : float
        xi: the fraction of true object pixels labelled object (neither shadow nor
        background). NaN without true object pixels.
    tp_s : int
        True shadow pixels predicted shadow.
    fn_s : int
        True shadow pixels predicted object or background.
    tp_f : int
        True object pixels predicted moving (object or shadow).
    fn_f : int
        True object pixels predicted background.
    tp_f_bar : int
        TPbar_F: true object pixels predicted object, ``tp_f`` minus those predicted shadow.
    """

    detection_rate: float
    discrimination_rate: float
    tp_s: int
    fn_s: int
    tp_f: int
    fn_f: int
    tp_f_bar: int

    @classmethod
    def from_counts(cls, tp_s: int, fn_s: int, tp_f: int, fn_f: int, tp_f_bar: int) -> ShadowRates:
        """Rates from pixel counts (e.g. summed over the frames of a sequence)."""
        counts = [int(v) for v in (tp_s, fn_s, tp_f, fn_f, tp_f_bar)]
        if min(counts) < 0 or counts[4] > counts[2]:
            raise InputError(
                "tp_s, fn_s, tp_f, fn_f, tp_f_bar: expected counts >= 0 with tp_f_bar <= tp_f, "
                f"got {counts}"
            )
        tp_s, fn_s, tp_f, fn_f, tp_f_bar = counts
        eta = tp_s / (tp_s + fn_s) if tp_s + fn_s else math.nan
        xi = tp_f_bar / (tp_f + fn_f) if tp_f + fn_f else math.nan
        return cls(eta, xi, tp_s, fn_s, tp_f, fn_f, tp_f_bar)


def shadow_rates(
    predicted_shadow: np.ndarray,
    predicted_foreground: np.ndarray,
    truth_shadow: np.ndarray,
    truth_foreground: np.ndarray,
) -> ShadowRates:
    """Shadow detection and discrimination rates of Prati et al. (2003).

    The "foreground" masks are the moving regions, object and shadow together (as eq. 5's
    mask); the shadow masks mark the shadow within them. Each pixel gets one label: shadow
    where the shadow mask is set (even outside the foreground mask), else object where the
    foreground mask is set, else background. With S and O the true shadow and object pixels
    and S', O', B' the predicted shadow, object and background pixels::

        TP_S = |S & S'|                 FN_S = |S & (O' | B')|
        TP_F = |O & (O' | S')|          FN_F = |O & B'|
        TPbar_F = TP_F - |O & S'| = |O & O'|

        eta = TP_S / (TP_S + FN_S)      (denominator |S|)
        xi  = TPbar_F / (TP_F + FN_F)   (denominator |O|)

    Parameters
    ----------
    predicted_shadow : (H, W) ndarray of bool
        Pixels detected as shadow (e.g. the output of eq. 6).
    predicted_foreground : (H, W) ndarray of bool
        Pixels detected as moving, shadow included (e.g. the mask of eq. 5).
    truth_shadow : (H, W) ndarray of bool
        True cast-shadow pixels.
    truth_foreground : (H, W) ndarray of bool
        True moving pixels, object and its shadow (the object is this minus ``truth_shadow``).

    Returns
    -------
    ShadowRates
        ``detection_rate`` eta and ``discrimination_rate`` xi (NaN where the denominator is
        0), with the counts.

    Raises
    ------
    ValueError
        If the masks are not bool (H, W) of one shape.

    References
    ----------
    Prati, Mikic, Trivedi and Cucchiara, IEEE TPAMI 25(7), 2003 (the metrics eta and xi).
    """
    ps, pf, ts, tf = _masks(
        predicted_shadow=predicted_shadow,
        predicted_foreground=predicted_foreground,
        truth_shadow=truth_shadow,
        truth_foreground=truth_foreground,
    )
    moving = ps | pf
    obj = tf & ~ts
    tp_s = _count(ts & ps)
    fn_s = _count(ts & ~ps)
    tp_f = _count(obj & moving)
    fn_f = _count(obj & ~moving)
    tp_f_bar = tp_f - _count(obj & ps)
    return ShadowRates.from_counts(tp_s, fn_s, tp_f, fn_f, tp_f_bar)


def _markers(name: str, value: np.ndarray, dims: int) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[2] != dims:
        raise InputError(
            f"{name}: expected shape (T, M, {dims}) or (M, {dims}), got {np.shape(value)}"
        )
    return arr


def pose_error_3d(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """HumanEva 3-D pose error per frame: mean Euclidean distance over the markers, mm.

    Parameters
    ----------
    estimate, truth : (T, M, 3) or (M, 3) ndarray
        Virtual markers (M = 15 for HumanEva), mm.

    Returns
    -------
    (T,) ndarray
        ``mean_m |estimate[t, m] - truth[t, m]|``.

    References
    ----------
    L. Sigal, A. O. Balan and M. J. Black, "HumanEva", IJCV 87, 2010, eq. 9 (toolbox
    ``@body_pose/error.m``).
    """
    a, b = _markers("estimate", estimate, 3), _markers("truth", truth, 3)
    if a.shape != b.shape:
        raise InputError(f"estimate and truth: shapes differ, {a.shape} and {b.shape}")
    return np.linalg.norm(a - b, axis=2).mean(axis=1)


def pose_error_2d(estimate_px: np.ndarray, truth_px: np.ndarray) -> np.ndarray:
    """HumanEva 2-D pose error per frame in one view: mean pixel distance over the markers.

    Parameters
    ----------
    estimate_px, truth_px : (T, M, 2) or (M, 2) ndarray
        Markers projected into the view (the project's own lens model), pixels.

    Returns
    -------
    (T,) ndarray
    """
    a, b = _markers("estimate_px", estimate_px, 2), _markers("truth_px", truth_px, 2)
    if a.shape != b.shape:
        raise InputError(f"estimate_px and truth_px: shapes differ, {a.shape} and {b.shape}")
    return np.linalg.norm(a - b, axis=2).mean(axis=1)


def sequence_error(per_frame: np.ndarray) -> tuple[float, float]:
    """Mean and standard deviation over frames of a per-frame error (HumanEva's report)."""
    arr = np.asarray(per_frame, dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise InputError(f"per_frame: expected a non-empty (T,) array, got shape {arr.shape}")
    return float(arr.mean()), float(arr.std())


@dataclass(frozen=True)
class MarkerAgreement:
    """Distances between two estimates of the same markers, raw and offset-removed.

    Attributes
    ----------
    raw : (T, M) ndarray
        ``|reference - estimate|`` per frame and marker, mm; NaN where either is missing.
    offset : (M, 3) ndarray
        Each marker's constant offset: the mean of ``reference - estimate`` over the frames
        where both exist (NaN for a marker never seen by both).
    aligned : (T, M) ndarray
        ``|reference - offset - estimate|``: what remains once the constant offset is removed
        (two systems placing a joint differently, e.g. a detector's hip against a joint centre,
        differ by about a constant).
    """

    raw: np.ndarray
    offset: np.ndarray
    aligned: np.ndarray

    @staticmethod
    def _mean(values: np.ndarray, axis: int) -> np.ndarray:
        seen = np.isfinite(values)
        total = np.where(seen, values, 0.0).sum(axis=axis)
        count = seen.sum(axis=axis)
        out = np.full(total.shape, np.nan)
        np.divide(total, count, out=out, where=count > 0)
        return out

    def per_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """(raw, aligned) mean over the markers present in each frame, (T,) each."""
        return self._mean(self.raw, 1), self._mean(self.aligned, 1)

    def per_marker(self) -> tuple[np.ndarray, np.ndarray]:
        """(raw, aligned) mean over the frames where each marker is present, (M,) each."""
        return self._mean(self.raw, 0), self._mean(self.aligned, 0)

    def frames_seen(self) -> np.ndarray:
        """Frames where each marker is present in both, (M,) int."""
        return np.isfinite(self.raw).sum(axis=0)


def marker_agreement(estimate: np.ndarray, reference: np.ndarray) -> MarkerAgreement:
    """Agreement of an estimate with a reference of the same markers (NaN = missing).

    Parameters
    ----------
    estimate, reference : (T, M, 3) ndarray
        The same frames and markers, mm.

    Returns
    -------
    MarkerAgreement
        A reference equal to the estimate shifted by a constant per marker gives the shift's
        length as ``raw`` and 0 as ``aligned``.
    """
    a = _markers("estimate", estimate, 3)
    b = _markers("reference", reference, 3)
    if a.shape != b.shape:
        raise InputError(f"estimate and reference: shapes differ, {a.shape} and {b.shape}")
    diff = b - a  # (T, M, 3)
    seen = np.all(np.isfinite(diff), axis=2)
    count = seen.sum(axis=0)
    total = np.where(seen[:, :, None], diff, 0.0).sum(axis=0)
    offset = np.full(total.shape, np.nan)
    np.divide(total, count[:, None], out=offset, where=count[:, None] > 0)
    raw = np.where(seen, np.linalg.norm(np.where(seen[:, :, None], diff, 0.0), axis=2), np.nan)
    rest = np.where(seen[:, :, None], diff - np.nan_to_num(offset)[None], 0.0)
    aligned = np.where(seen, np.linalg.norm(rest, axis=2), np.nan)
    return MarkerAgreement(raw, offset, aligned)


#: The distal markers of each limb in the HumanEva order of 15 markers (pelvis, thorax, head,
#: shoulder, elbow, wrist left, the same right, hip, knee, ankle left, the same right): a limb
#: is judged by the markers its own joints move (elbow and wrist; knee and ankle).
LIMB_MARKERS: dict[str, tuple[int, ...]] = {
    "arm_l": (4, 5),
    "arm_r": (7, 8),
    "leg_l": (10, 11),
    "leg_r": (13, 14),
}


@dataclass(frozen=True)
class LimbSwaps:
    """Left-right swaps of an estimate against the truth.

    Attributes
    ----------
    limbs : tuple of str
        Limb names, the columns of :attr:`swapped` (keys of :data:`LIMB_MARKERS`).
    swapped : (T, L) bool ndarray
        Whether the limb's markers are nearer, in sum, to the other side's true markers than to
        their own.
    """

    limbs: tuple[str, ...]
    swapped: np.ndarray

    @property
    def frames(self) -> np.ndarray:
        """(T,) bool: some leg or arm is on the wrong side in the frame."""
        return self.swapped.any(axis=1)

    @property
    def share(self) -> float:
        """Share of frames with a leg or an arm on the wrong side, in [0, 1]."""
        return float(self.frames.mean())

    def limb_share(self, limb: str) -> float:
        """Share of frames in which ``limb`` is on the wrong side."""
        return float(self.swapped[:, self.limbs.index(limb)].mean())


def limb_swaps(
    estimate: np.ndarray,
    truth: np.ndarray,
    limbs: dict[str, tuple[int, ...]] | None = None,
) -> LimbSwaps:
    """Frames in which a leg or an arm is closer to the other side's true position.

    For a limb with markers ``i`` and its mirror with markers ``j`` (same order), the limb is
    swapped in frame t when ``sum |e[t, i] - g[t, j]| < sum |e[t, i] - g[t, i]|``: the estimated
    limb sits nearer where the other side truly is than where it should be. A leg that has
    crossed over, or an arm tracked on the other arm's silhouette, counts; a limb merely lost
    somewhere away from both does not.

    Parameters
    ----------
    estimate, truth : (T, 15, 3) or (15, 3) ndarray
        HumanEva markers, mm.
    limbs : dict, optional
        Limb name -> marker indices; default :data:`LIMB_MARKERS`. Every limb needs its mirror
        (``_l`` and ``_r``) with as many markers.

    Returns
    -------
    LimbSwaps
    """
    a, b = _markers("estimate", estimate, 3), _markers("truth", truth, 3)
    if a.shape != b.shape:
        raise InputError(f"estimate and truth: shapes differ, {a.shape} and {b.shape}")
    table = LIMB_MARKERS if limbs is None else limbs
    names = tuple(table)
    out = np.zeros((a.shape[0], len(names)), dtype=bool)
    for c, name in enumerate(names):
        mirror = _mirror_name(name)
        if mirror not in table or len(table[mirror]) != len(table[name]):
            raise InputError(f"limbs: {name!r} needs its mirror {mirror!r} with as many markers")
        own, other = list(table[name]), list(table[mirror])
        if max(own + other) >= a.shape[1]:
            raise InputError(f"limbs: marker index out of range for {a.shape[1]} markers")
        d_own = np.linalg.norm(a[:, own] - b[:, own], axis=2).sum(axis=1)
        d_other = np.linalg.norm(a[:, own] - b[:, other], axis=2).sum(axis=1)
        out[:, c] = d_other < d_own
    return LimbSwaps(names, out)


def _mirror_name(name: str) -> str:
    if name.endswith("_l"):
        return name[:-2] + "_r"
    if name.endswith("_r"):
        return name[:-2] + "_l"
    return name
