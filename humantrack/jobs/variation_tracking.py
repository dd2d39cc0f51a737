"""Methods 3 and 4 across the named studio variations: does the tracker carry over?

For each variation of :mod:`humantrack.render.studio.variations` (light, floor and wall
materials, sensor noise, 3-, 4- and 6-camera rigs, body colours and sizes) the first frames of
a clip are rendered (cached beside the results), the silhouettes extracted and the clip tracked
from its first true state:

- **method 3**, the paper's: the improved silhouettes with the paper's fixed parameters
  (:func:`~humantrack.jobs.experiment.paper_silhouette_config`), view adaptive fusion and the
  paper's annealed particle filter;
- **method 4**, humantrack's default: the improved silhouettes with every parameter estimated
  from the sequence (:class:`~humantrack.silhouette.config.SilhouetteConfig` defaults), view
  adaptive fusion and method 4's search (:data:`humantrack.config.METHOD4_SEARCH`), with the
  motion prior learned from the bundled clips other than the tracked one.

Nothing is tuned on any variation. Each run reports the mean 3-D error, every marker's error,
and the share of frames with a leg or an arm on the wrong side
(:func:`~humantrack.metrics.limb_swaps`). The ratio to the default studio's error is what the
issue of carrying over asks about: within 1.25x for method 4.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack.body.kinematics import markers
from humantrack.body.layout import MARKER_NAMES
from humantrack.datasets import CMU_CLIPS
from humantrack.errors import InputError
from humantrack.fileio import atomic_write_text
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.jobs.experiment import (
    clip_silhouettes,
    paper_silhouette_config,
    subject_prior,
    track_clip,
)
from humantrack.jobs.search_ablation import VARIANTS
from humantrack.metrics import limb_swaps
from humantrack.render.studio.synth import synthesize_clip
from humantrack.render.studio.variations import variation
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.tracking.apf import APFConfig

__all__ = ["METHODS", "track_variations", "ratio_table"]

#: The methods compared by default (module notes).
METHODS = ("method3", "method4")
#: Searches of the method-4 family that ``methods`` may also name, from the ablation's
#: variants: "method4-fixed" is method 4 with the refinement's steps only shrinking (method 4
#: before 2026-12-24), for comparison.
SEARCHES = {name: VARIANTS[name] for name in ("method4", "method4-fixed")}
#: The results table, rewritten after every run.
TABLE = "variation_tracking.csv"


def _silhouettes(seq: SequenceFolder, method: str, scale: int) -> tuple[list, list]:
    """The tracker's improved masks (T, K) at 1/``scale`` and frame 0's at full size (K)."""
    config = paper_silhouette_config() if method == "method3" else SilhouetteConfig()
    sils = clip_silhouettes(seq, config, scale)
    return sils["improved"], sils["improved_first"][0]


def _track(seq, sils, first, method: str, seed: int, apf: APFConfig, scale: int, clip: str):
    if method == "method3":
        return track_clip(seq, sils, "adaptive", seed, apf, scale, None, first)
    return track_clip(
        seq, sils, "adaptive", seed, apf, scale, None, first,
        search=SEARCHES[method], prior=subject_prior(clip),
    )  # fmt: skip


def track_variations(
    out_dir: str | Path,
    names: Sequence[str],
    clip: str = "walk",
    frames: int = 40,
    seeds: Sequence[int] = (0,),
    methods: Sequence[str] = METHODS,
    apf: APFConfig | None = None,
    scale: int = 4,
    studio_seed: int = 0,
    log: Callable[[str], None] = print,
) -> pd.DataFrame:
    """Render, extract and track ``clip`` in every variation; one row per run.

    Parameters
    ----------
    out_dir : str or Path
        Renders go to ``out_dir/<variation>/``; the table to ``out_dir/variation_tracking.csv``,
        rewritten after every run (rows already there for the same variation, clip, frames,
        method and seed are kept and not run again, so an interrupted run resumes).
    names : sequence of str
        Variation names (``"default"`` is the default studio).
    clip : str
        One of the bundled clips.
    frames : int
        First frames rendered and tracked.
    seeds : sequence of int
        Tracker seeds.
    methods : sequence of str
        Of :data:`METHODS`.
    apf : APFConfig, optional
        Default: the paper's 5 layers x 200 particles.
    scale : int
        Resolution divisor of the silhouette comparison.
    studio_seed : int
        The studio's rendering seed (noise, compression).

    Returns
    -------
    pandas.DataFrame
        Columns variation, clip, cameras, method, seed, frames, mean_mm, swap_share,
        s_per_frame (tracking only) and ``<marker>_mm`` for the 15 markers.
    """
    if clip not in CMU_CLIPS:
        raise InputError(f"unknown {clip!r}; expected one of {list(CMU_CLIPS)}", field="clip")
    known = ["method3", *SEARCHES]
    bad = [m for m in methods if m not in known]
    if bad:
        raise InputError(f"unknown {bad}; expected some of {known}", field="methods")
    found = [variation(n) for n in names]  # unknown names fail before any rendering
    apf = APFConfig() if apf is None else apf
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / TABLE
    rows = pd.read_csv(path).to_dict("records") if path.is_file() else []
    done = {(r["variation"], r["clip"], r["frames"], r["method"], r["seed"]) for r in rows}
    for v in found:
        cams = v.cameras()
        folder = synthesize_clip(
            clip, out / v.name, config=v.studio, seed=studio_seed, cameras=cams, max_frames=frames
        )
        seq = SequenceFolder(folder)
        truth = seq.ground_truth_joints()[1]
        shape = seq.ground_truth_shape()
        for method in methods:
            todo = [s for s in seeds if (v.name, clip, frames, method, s) not in done]
            if not todo:
                continue
            sils, first = _silhouettes(seq, method, scale)
            for seed in todo:
                t0 = time.perf_counter()
                states, errors = _track(seq, sils, first, method, seed, apf, scale, clip)
                est = markers(states, shape)
                ref = truth[: len(states)]
                per_marker = np.linalg.norm(est - ref, axis=2).mean(axis=0)
                row = {
                    "variation": v.name,
                    "clip": clip,
                    "cameras": len(cams),
                    "method": method,
                    "seed": seed,
                    "frames": len(states),
                    "mean_mm": float(errors.mean()),
                    "swap_share": limb_swaps(est, ref).share,
                    "s_per_frame": (time.perf_counter() - t0) / len(states),
                }
                row.update(
                    {f"{m}_mm": float(e) for m, e in zip(MARKER_NAMES, per_marker, strict=True)}
                )
                rows.append(row)
                log(
                    f"{v.name} {clip} {method} seed {seed}: {row['mean_mm']:.1f} mm, swaps "
                    f"{row['swap_share']:.3f}, {row['s_per_frame']:.2f} s/frame"
                )
                atomic_write_text(path, pd.DataFrame(rows).to_csv(index=False, float_format="%.4f"))
    return pd.DataFrame(rows)


def ratio_table(rows: pd.DataFrame) -> pd.DataFrame:
    """Per variation and method: mean error over seeds, its ratio to the ``default``
    variation's of the same method, and the swap share (variation x method rows)."""
    table = rows.groupby(["variation", "method"], sort=False)[["mean_mm", "swap_share"]].mean()
    table = table.reset_index()
    base = table[table["variation"] == "default"].set_index("method")["mean_mm"]
    table["ratio_to_default"] = table.apply(
        lambda r: r["mean_mm"] / base.get(r["method"], np.nan), axis=1
    )
    return table
