"""Ablation of method 4's search on the studio clips: each idea alone, then combined.

Every variant tracks with the improved silhouettes (or the studio's true person masks) and view
adaptive fusion, from the first frame's true state, as method 3 of the paper's experiment
(:mod:`humantrack.jobs.experiment`); only :class:`~humantrack.tracking.search.SearchConfig`
differs. The motion prior, where a variant uses it, is learned from the bundled clips other
than the tracked one (:func:`~humantrack.jobs.experiment.subject_prior`).

Each run reports the mean 3-D error, the error of every marker, the share of frames with a leg
or an arm on the wrong side (:func:`~humantrack.metrics.limb_swaps`), the fused cost of the
estimate against the truth's, and the seconds per frame.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack.body.kinematics import markers
from humantrack.body.layout import MARKER_NAMES
from humantrack.config import METHOD4_SEARCH
from humantrack.datasets import CMU_CLIPS
from humantrack.errors import InputError
from humantrack.fileio import atomic_write_text
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.jobs.experiment import (
    clip_silhouettes,
    paper_silhouette_config,
    subject_prior,
    track_clip,
    true_silhouettes,
)
from humantrack.jobs.studio import synthesize_default
from humantrack.likelihood.fusion import fuse_equal
from humantrack.likelihood.silhouette import prepare_silhouettes, view_costs
from humantrack.metrics import limb_swaps
from humantrack.tracking.apf import APFConfig
from humantrack.tracking.search import SearchConfig

__all__ = ["VARIANTS", "search_ablation"]

_OFF = SearchConfig()
#: Variant name -> search. "paper" is method 3's filter; each other single idea changes one
#: thing; "method4" is the combination :data:`humantrack.config.METHOD4_SEARCH`.
VARIANTS: dict[str, SearchConfig] = {
    "paper": _OFF,
    "partitions": replace(_OFF, partitions="torso_limbs", torso_layers=3, limb_layers=2),
    "chains": replace(_OFF, partitions="chains", torso_layers=3, limb_layers=2),
    "spread": replace(_OFF, spread=0.7),
    "prior": replace(_OFF, prior="mocap"),
    "refine": replace(_OFF, refine_iterations=10),
    "swaps": replace(_OFF, swap_moves=True),
    "refine20": replace(_OFF, refine_iterations=20),
    "refine+swaps": replace(_OFF, refine_iterations=10, swap_moves=True),
    "refine+partitions": replace(
        _OFF, partitions="torso_limbs", torso_layers=3, limb_layers=2, refine_iterations=10
    ),
    "refine+prior": replace(_OFF, prior="mocap", refine_iterations=10),
    "refine+chains": replace(
        _OFF, partitions="chains", torso_layers=3, limb_layers=2, refine_iterations=10
    ),
    "method4": METHOD4_SEARCH,
    "method4+step1": replace(METHOD4_SEARCH, refine_step=1.0),
    "method4-fixed": replace(METHOD4_SEARCH, refine_expand=1.0, refine_expand_moved=False),
    "method4+expand2all": replace(METHOD4_SEARCH, refine_expand_moved=False),
    "method4+chains": replace(METHOD4_SEARCH, partitions="chains", torso_layers=3, limb_layers=2),
    "method4+partitions": replace(
        METHOD4_SEARCH, partitions="torso_limbs", torso_layers=3, limb_layers=2
    ),
    "method4+chains1": replace(METHOD4_SEARCH, partitions="chains", torso_layers=1, limb_layers=1),
    "method4+layers11": replace(METHOD4_SEARCH, torso_layers=11),
    "method4+rounds30": replace(METHOD4_SEARCH, refine_iterations=30),
    "all": replace(
        METHOD4_SEARCH,
        partitions="torso_limbs",
        torso_layers=3,
        limb_layers=2,
        refine_iterations=10,
        swap_moves=True,
    ),
}


def _silhouettes(
    seq: SequenceFolder, masks: str, scale: int, stop: int | None, cache: Path
) -> tuple[list[list[np.ndarray]], list[np.ndarray]]:
    """The tracker's masks (T, K) at 1/``scale`` and frame 0's at full size (K), kept in
    ``cache`` (an ``.npz`` per clip, kind, scale and length) so that later runs reuse them."""
    path = cache / f"{masks}-s{scale}-n{stop or 0}.npz"
    if path.is_file():
        with np.load(path) as data:
            small, full = data["small"], data["first"]
        return [list(views) for views in small], list(full)
    if masks == "true":
        sils, first = true_silhouettes(seq, scale, stop)
    else:
        extracted = clip_silhouettes(seq, paper_silhouette_config(), scale, stop)
        sils, first = extracted["improved"], extracted["improved_first"][0]
    cache.mkdir(parents=True, exist_ok=True)
    partial = path.with_suffix(".partial.npz")
    np.savez_compressed(partial, small=np.array(sils), first=np.array(first))
    partial.replace(path)
    return sils, first


def _cost(seq, shape, masks, states, scale: int) -> np.ndarray:
    """Fused equal-weight cost (eq. 7) of one state per frame, (T,)."""
    out = []
    for t, state in enumerate(states):
        prepared = prepare_silhouettes(seq.cameras, masks[t], scale)
        out.append(fuse_equal(view_costs(state[None], shape, seq.cameras, prepared, scale))[0])
    return np.array(out)


def _frame_rows(
    key: dict[str, object],
    errors: np.ndarray,
    cost: np.ndarray,
    truth_cost: np.ndarray,
    swapped: np.ndarray,
    marker_errors: np.ndarray,
) -> list[dict[str, object]]:
    """One row per frame of a run: ``key``'s columns, then the 3-D error (T,), the fused cost of
    the estimate and of the truth (T,), whether a limb is on the wrong side (T,) and each
    marker's error (T, 15) as ``<marker>_mm``."""
    rows = []
    for t in range(len(errors)):
        row = {**key, "frame": t, "error_mm": float(errors[t]), "cost": float(cost[t])}
        row.update({"truth_cost": float(truth_cost[t]), "swapped": bool(swapped[t])})
        pairs = zip(MARKER_NAMES, marker_errors[t], strict=True)
        row.update({f"{m}_mm": float(v) for m, v in pairs})
        rows.append(row)
    return rows


def search_ablation(
    out_dir: str | Path,
    variants: Sequence[str],
    clips: Sequence[str] = ("jog",),
    seeds: Sequence[int] = (0,),
    max_frames: int | None = 40,
    masks: str = "improved",
    apf: APFConfig | None = None,
    scale: int = 4,
    studio_root: str | Path | None = None,
    log: Callable[[str], None] = print,
) -> pd.DataFrame:
    """Track every clip with every variant and seed; write and return one row per run.

    Parameters
    ----------
    out_dir : str or Path
        Where ``ablation.csv`` (one row per run) and ``frames.csv`` (one row per run and
        frame: 3-D error, the estimate's and the truth's fused cost, whether a limb is on the
        wrong side, and each marker's error) are written; the masks are kept beside it, in
        ``../ablation-masks/<clip>/``, for the next runs.
    variants : sequence of str
        Keys of :data:`VARIANTS`.
    clips, seeds, max_frames
        The bundled clips, tracker seeds and the first frames tracked (None: all).
    masks : str
        ``"improved"`` (the paper's silhouettes) or ``"true"`` (the studio's person masks).
    apf : APFConfig, optional
        Layers and particles (default: the paper's 5 x 200).
    scale : int
        Resolution divisor of the silhouette comparison.
    studio_root : str or Path, optional
        Where the studio clips are rendered (whole, once) or found; default the cache.

    Returns
    -------
    pandas.DataFrame
        Columns clip, variant, masks, seed, frames, mean_mm, swap_share, cost, truth_cost,
        s_per_frame, and ``<marker>_mm`` for each of the 15 markers.
    """
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise InputError(f"unknown {unknown}; expected some of {list(VARIANTS)}", field="variants")
    if masks not in ("improved", "true"):
        raise InputError(f"expected 'improved' or 'true', found {masks!r}", field="masks")
    bad = [c for c in clips if c not in CMU_CLIPS]
    if bad:
        raise InputError(f"unknown {bad}; expected some of {list(CMU_CLIPS)}", field="clips")
    apf = APFConfig() if apf is None else apf
    folders = synthesize_default(studio_root, clips=clips, record=False)
    rows, frame_rows = [], []
    for clip, folder in zip(clips, folders, strict=True):
        seq = SequenceFolder(folder)
        cache = Path(out_dir).parent / "ablation-masks" / clip
        sils, first = _silhouettes(seq, masks, scale, max_frames, cache)
        prior = subject_prior(clip)
        shape = seq.ground_truth_shape()
        truth_states = seq.ground_truth_states()[1][: len(sils)]
        truth = seq.ground_truth_joints()[1][: len(sils)]
        truth_costs = _cost(seq, shape, sils, truth_states, scale)
        truth_cost = float(truth_costs.mean())
        for name in variants:
            search = VARIANTS[name]
            for seed in seeds:
                t0 = time.perf_counter()
                states, errors = track_clip(
                    seq, sils, "adaptive", seed, apf, scale, None, first,
                    search=search, prior=prior if search.prior == "mocap" else None,
                )  # fmt: skip
                seconds = (time.perf_counter() - t0) / len(states)
                est = markers(states, shape)
                marker_errors = np.linalg.norm(est - truth, axis=2)
                per_marker = marker_errors.mean(axis=0)
                frame_cost = _cost(seq, shape, sils, states, scale)
                swaps = limb_swaps(est, truth)
                key = {"clip": clip, "variant": name, "seed": seed}
                frame_rows += _frame_rows(
                    key, errors, frame_cost, truth_costs, swaps.frames, marker_errors
                )
                row = {
                    "clip": clip,
                    "variant": name,
                    "masks": masks,
                    "seed": seed,
                    "frames": len(states),
                    "mean_mm": float(errors.mean()),
                    "swap_share": swaps.share,
                    "cost": float(frame_cost.mean()),
                    "truth_cost": truth_cost,
                    "s_per_frame": seconds,
                }
                pairs = zip(MARKER_NAMES, per_marker, strict=True)
                row.update({f"{m}_mm": float(v) for m, v in pairs})
                rows.append(row)
                log(
                    f"{clip} {masks} {name} seed {seed}: {errors.mean():.1f} mm, swaps "
                    f"{row['swap_share']:.2f}, cost {row['cost']:.4f} (truth {truth_cost:.4f}), "
                    f"{seconds:.2f} s/frame"
                )
                table = pd.DataFrame(rows)
                atomic_write_text(
                    Path(out_dir) / "ablation.csv", table.to_csv(index=False, float_format="%.4f")
                )
                atomic_write_text(
                    Path(out_dir) / "frames.csv",
                    pd.DataFrame(frame_rows).to_csv(index=False, float_format="%.4f"),
                )
    return pd.DataFrame(rows)
