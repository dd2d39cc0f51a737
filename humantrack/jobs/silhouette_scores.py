"""Measure the silhouette chains against ground truth, beside the tools people would use instead.

For every view-frame of a studio sequence (which knows the true person and cast-shadow masks)
this job runs, from the same background plates:

``baseline``
    eq. 5 at the baseline's large delta, then small components removed (HumanEva baseline),
    the delta tuned from the true shadows (an upper bound);
``baseline_est``
    the same with the delta estimated without ground truth
    (:mod:`humantrack.silhouette.calibrate`);
``eq5``
    eq. 5 with delta omitted: person and cast shadow;
``shadow_free``
    ``eq5`` minus the HSV shadow test of eq. 6, small components removed;
``improved``
    ``shadow_free`` refined by the localized level set, small components removed (the paper);
``mog2``, ``knn``
    OpenCV's ``BackgroundSubtractorMOG2`` (``detectShadows=True``; its shadow label is not
    foreground) and ``BackgroundSubtractorKNN``, trained on the plates, then run on the frames;
``morph_cv``
    scikit-image's ``morphological_chan_vese`` in place of the localized level set, from the
    same start, in the same region, on the same feature image.

Scores are pooled over views and frames: precision, recall and F-measure of the foreground
against the true person mask, and for the shadow tests (eq. 6 and MOG2's) the shadow detection
and discrimination rates of Prati et al. 2003.

Baseline delta: tuned per camera from the studio's true shadows by
:func:`humantrack.silhouette.delta.calibrate_baseline_delta` (``baseline``), and estimated
from the sequence (``baseline_est``). The improved chain uses the parameters
:func:`~humantrack.silhouette.calibrate.calibrate_sequence` estimates, as
``config.calibration`` asks.

With ``plates=False`` the plates are ignored, as if the sequence had none: every stage then runs
on the background ``config.background.without_plates`` estimates from the frames
(:mod:`humantrack.silhouette.plate_free`), and the peers learn from the frames alone.
:attr:`ClipScores.unknown` then holds, per camera, the share of the image whose background is
unknown and the share of the true person's pixels (over the frames scored) that fall there.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from skimage.segmentation import morphological_chan_vese

from humantrack import checks
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.metrics import (
    SegmentationScores,
    ShadowRates,
    segmentation_scores,
    shadow_rates,
)
from humantrack.pipeline.stages import sequence_backgrounds
from humantrack.silhouette.calibrate import calibrate_sequence
from humantrack.silhouette.chain import (
    ViewBackground,
    baseline_silhouette,
    level_set_feature,
)
from humantrack.silhouette.cleanup import cleanup
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.delta import calibrate_baseline_delta
from humantrack.silhouette.floor_shadow import floor_shadow_test, improved_silhouettes

__all__ = [
    "STAGES",
    "SHADOW_STAGES",
    "ClipScores",
    "evaluate_sequence",
]

STAGES = ("baseline", "baseline_est", "eq5", "shadow_free", "improved", "mog2", "knn", "morph_cv")
SHADOW_STAGES = ("eq6", "mog2")


@dataclass
class _Counts:
    tp: int = 0
    fp: int = 0
    fn: int = 0

    def add(self, predicted: np.ndarray, truth: np.ndarray) -> None:
        s = segmentation_scores(predicted, truth)
        self.tp += s.tp
        self.fp += s.fp
        self.fn += s.fn

    def scores(self) -> SegmentationScores:
        return SegmentationScores.from_counts(self.tp, self.fp, self.fn)


@dataclass
class _ShadowCounts:
    tp_s: int = 0
    fn_s: int = 0
    tp_f: int = 0
    fn_f: int = 0
    tp_f_bar: int = 0

    def add(
        self, shadow: np.ndarray, moving: np.ndarray, true_shadow: np.ndarray, person: np.ndarray
    ):
        """``moving``: the detected moving region, shadow included (metrics.shadow_rates)."""
        r = shadow_rates(shadow, moving, true_shadow, person | true_shadow)
        self.tp_s += r.tp_s
        self.fn_s += r.fn_s
        self.tp_f += r.tp_f
        self.fn_f += r.fn_f
        self.tp_f_bar += r.tp_f_bar

    def rates(self) -> ShadowRates:
        return ShadowRates.from_counts(self.tp_s, self.fn_s, self.tp_f, self.fn_f, self.tp_f_bar)


@dataclass
class ClipScores:
    """Pooled scores of one sequence: per stage, and per shadow test.

    ``plates`` says whether the plates were used; ``unknown`` maps each camera to (share of
    the image whose background is unknown, share of the true person's pixels there)."""

    name: str
    frames: int
    log10_delta_baseline: tuple[float, ...]
    log10_delta_estimated: tuple[float, ...] = ()
    stages: dict[str, SegmentationScores] = field(default_factory=dict)
    shadows: dict[str, ShadowRates] = field(default_factory=dict)
    seconds_per_view_frame: dict[str, float] = field(default_factory=dict)
    plates: bool = True
    unknown: dict[str, tuple[float, float]] = field(default_factory=dict)


def _plates(seq: SequenceFolder, camera: str) -> list[np.ndarray]:
    src = seq.background(camera)
    if src is None:
        return []
    return [img for _, img in src.frames()]


def _roi(mask: np.ndarray, margin: int) -> tuple[slice, slice] | None:
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return None
    r0, r1 = max(rows.min() - margin, 0), min(rows.max() + margin + 1, mask.shape[0])
    c0, c1 = max(cols.min() - margin, 0), min(cols.max() + margin + 1, mask.shape[1])
    return slice(r0, r1), slice(c0, c1)


def evaluate_sequence(
    sequence_dir,
    config: SilhouetteConfig | None = None,
    max_frames: int | None = None,
    stages: Sequence[str] = STAGES,
    progress: Callable[[str, int, int], None] | None = None,
    plates: bool = True,
    log: Callable[[str], None] | None = None,
    frame_step: int = 1,
) -> ClipScores:
    """Score every stage and peer on a sequence with ground-truth masks (see module notes);
    with ``plates=False`` as if it had no plates. ``log`` hears how each plate-free background
    was made. ``frame_step`` scores every ``frame_step``-th frame of the first ``max_frames``
    (all frames by default; the peers, which learn as they go, then see only those); the
    backgrounds always come from the whole sequence."""
    config = SilhouetteConfig() if config is None else config
    seq = SequenceFolder(sequence_dir)
    cams = seq.camera_names
    backgrounds = sequence_backgrounds(seq, config, log=log, plates=plates)
    peers = {}
    for cam in cams:
        plates_of_cam = _plates(seq, cam) if plates else []
        mog = cv2.createBackgroundSubtractorMOG2(detectShadows=True)
        knn = cv2.createBackgroundSubtractorKNN(detectShadows=True)
        for plate in plates_of_cam:
            mog.apply(plate[:, :, ::-1])
            knn.apply(plate[:, :, ::-1])
        peers[cam] = (mog, knn)
    if "baseline" in stages:
        deltas = calibrate_baseline_delta(seq, backgrounds)
    else:  # not scored: the configured deltas, without the calibration's cost
        value = config.background.log10_delta_baseline
        deltas = tuple(value) if isinstance(value, tuple | list) else (float(value),) * len(cams)
    # Estimated with the baseline's delta always, so that baseline_est is scored even when
    # config fixes the other parameters (the chains apply only what config asks for).
    own_delta = replace(config.calibration, baseline_delta="sequence")
    estimated_cfg = replace(config, calibration=own_delta)
    backgrounds = calibrate_sequence(seq, backgrounds, estimated_cfg)
    estimated = tuple(backgrounds[c].calibration.log10_delta_baseline for c in cams)
    n = seq.n_frames if max_frames is None else min(max_frames, seq.n_frames)
    frame_step = checks.integer(frame_step, "frame_step", low=1)
    counts = {s: _Counts() for s in stages}
    person_in_unknown = {cam: [0, 0] for cam in cams}
    shadow_counts = {s: _ShadowCounts() for s in SHADOW_STAGES}
    timing = {s: 0.0 for s in ("baseline", "improved", "mog2", "knn", "morph_cv")}
    floor_test = floor_shadow_test(seq.cameras, config)
    for frame in seq.frames(0, n):
        if frame.index % frame_step:
            continue
        t0 = time.perf_counter()
        improved = improved_silhouettes(
            [frame.images[c] for c in cams], [backgrounds[c] for c in cams], config, floor_test
        )
        timing["improved"] += time.perf_counter() - t0
        for k, cam in enumerate(cams):
            image = frame.images[cam]
            person = seq.ground_truth_mask(cam, frame.index, "masks")
            true_shadow = seq.ground_truth_mask(cam, frame.index, "shadows")
            if person is None or true_shadow is None:
                continue
            bg = backgrounds[cam]
            if bg.unknown is not None:
                person_in_unknown[cam][0] += int(np.count_nonzero(person & bg.unknown))
            person_in_unknown[cam][1] += int(np.count_nonzero(person))
            t0 = time.perf_counter()
            base = baseline_silhouette(image, bg, config, k, log10_delta=deltas[k])
            timing["baseline"] += time.perf_counter() - t0
            imp = improved[k]
            results = {
                "baseline": base.silhouette,
                "baseline_est": baseline_silhouette(image, bg, estimated_cfg, k).silhouette,
                "eq5": imp.foreground,
                "shadow_free": imp.shadow_free,
                "improved": imp.silhouette,
            }
            shadow_counts["eq6"].add(imp.shadow, imp.foreground, true_shadow, person)
            mog, knn = peers[cam]
            if "mog2" in stages:
                t0 = time.perf_counter()
                out = mog.apply(image[:, :, ::-1])
                timing["mog2"] += time.perf_counter() - t0
                results["mog2"] = out == 255
                shadow_counts["mog2"].add(out == 127, out > 0, true_shadow, person)
            if "knn" in stages:
                t0 = time.perf_counter()
                results["knn"] = knn.apply(image[:, :, ::-1]) == 255
                timing["knn"] += time.perf_counter() - t0
            if "morph_cv" in stages:
                t0 = time.perf_counter()
                results["morph_cv"] = _morph_cv(image, bg, imp.shadow_free, config)
                timing["morph_cv"] += time.perf_counter() - t0
            for s in stages:
                counts[s].add(results[s], person)
        if progress is not None:
            progress(seq.info.name, frame.index + 1, n)
    n_scored = len(range(0, n, frame_step))
    views = max(n_scored * len(cams), 1)
    return ClipScores(
        name=seq.info.name,
        frames=n_scored,
        log10_delta_baseline=deltas,
        log10_delta_estimated=estimated,
        stages={s: c.scores() for s, c in counts.items()},
        shadows={s: c.rates() for s, c in shadow_counts.items()},
        seconds_per_view_frame={s: t / views for s, t in timing.items()},
        plates=plates,
        unknown={
            cam: (
                0.0 if backgrounds[cam].unknown is None else float(backgrounds[cam].unknown.mean()),
                inside / max(total, 1),
            )
            for cam, (inside, total) in person_in_unknown.items()
        },
    )


def _morph_cv(
    image: np.ndarray, bg: ViewBackground, start: np.ndarray, config: SilhouetteConfig
) -> np.ndarray:
    """``morphological_chan_vese`` from ``start`` in the level set's region, same feature."""
    lc = config.levelset
    roi = _roi(start, lc.margin + lc.radius)
    if roi is None:
        return start.copy()
    feature = level_set_feature(image, bg, lc.feature)[roi]
    seg = morphological_chan_vese(feature, num_iter=lc.iterations, init_level_set=start[roi])
    out = start.copy()
    out[roi] = seg.astype(bool)
    return cleanup(out, config.cleanup)
