"""The main job on the bundled data: film, extract silhouettes, track with all four methods.

1. Film the bundled CMU clips in the synthetic studio with the default HumanEva-II-like rig, or
   reuse them from the cache (:func:`humantrack.jobs.studio.synthesize_default`).
2. For every clip and each method of :data:`humantrack.config.METHODS` (the paper's three:
   baseline silhouettes with equal fusion, improved silhouettes with equal fusion, improved
   silhouettes with view adaptive fusion, each with the paper's filter; then method 4, which
   adds humantrack's search), run :func:`humantrack.jobs.track.run_track` from the first
   frame's true state: a complete run folder per method (joints, poses, TRC, metrics, config,
   log).
3. Record every clip to one ``.rrd`` in which the methods share the images, silhouettes
   and ground truth, each with its own body, outlines, particles and error curves
   (``world/method1`` ...; ``metrics/error_3d_mm/method1`` ...).
4. Write ``errors.csv`` (every frame of every run), ``summary.csv`` (mean and standard deviation
   of the 3-D error per clip and method) and an error-curve PNG per clip like the paper's Fig. 3.

The default (walk and jog, every frame, 5 layers x 200 particles, one seed) takes a few minutes
on 2 cores; :data:`QUICK` settings (20 jog frames, 3 layers x 60 particles) under a minute.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import pandas as pd

from humantrack.config import METHODS, Method, TrackConfig, apply_overrides, resolve
from humantrack.fileio import atomic_write_text
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.jobs.experiment import error_figure
from humantrack.jobs.studio import synthesize_default
from humantrack.jobs.track import run_track
from humantrack.progress import LOGGER_NAME
from humantrack.record.rerun_sink import TRACK_SERIES, RerunSink

__all__ = ["DemoSettings", "DEFAULT", "QUICK", "DemoResult", "run_demo", "summary_table"]

log = logging.getLogger(LOGGER_NAME)


@dataclass(frozen=True)
class DemoSettings:
    """What the demo runs.

    Attributes
    ----------
    clips : tuple of str
    max_frames : int or None
        First frames of each clip (None: all).
    layers, particles : int
        Annealed particle filter size.
    scale : int
        Resolution divisor of the silhouette comparison.
    seeds : tuple of int
        Tracker seeds (one run per method and seed; the recording shows the first).
    """

    clips: tuple[str, ...] = ("walk", "jog")
    max_frames: int | None = None
    layers: int = 5
    particles: int = 200
    scale: int = 4
    seeds: tuple[int, ...] = (0,)


#: The full demo: walk (172 frames) and jog (87), the paper's filter size.
DEFAULT = DemoSettings()
#: ``--quick``: 20 frames of the jog, a smaller filter.
QUICK = DemoSettings(clips=("jog",), max_frames=20, layers=3, particles=60)


@dataclass(frozen=True)
class DemoResult:
    """Outputs of the demo."""

    out_dir: Path
    errors: pd.DataFrame
    summary: pd.DataFrame
    recordings: list[Path]
    figures: list[Path]
    sequences: list[Path]


def summary_table(summary: pd.DataFrame) -> str:
    """Plain-text table: one row per clip, the mean 3-D error of each method."""
    methods = [m.label for m in METHODS]
    widths = [max(22, len(m)) for m in methods]
    head = f"{'clip':<8} {'frames':>6}  " + "  ".join(
        f"{m:>{w}}" for m, w in zip(methods, widths, strict=True)
    )
    lines = [head]
    for clip, rows in summary.groupby("clip", sort=False):
        cells = []
        for m, w in zip(methods, widths, strict=True):
            row = rows[rows["method"] == m]
            if row.empty:
                cells.append(f"{'-':>{w}}")
                continue
            mean, std = float(row["mean_mm"].iloc[0]), float(row["std_mm"].iloc[0])
            cells.append(f"{mean:>{w - 9}.1f} +- {std:>5.1f}")
        lines.append(f"{clip:<8} {int(rows['frames'].iloc[0]):>6}  " + "  ".join(cells))
    return "\n".join(lines)


def run_demo(
    out_dir: str | Path,
    settings: DemoSettings = DEFAULT,
    studio_seed: int = 0,
    cache_root: str | Path | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> DemoResult:
    """Run the demo (see the module notes) into ``out_dir``.

    Parameters
    ----------
    out_dir : str or Path
        ``<clip>.rrd``, ``error_<clip>.png``, ``errors.csv``, ``summary.csv`` and one run folder
        per clip and method, ``<clip>/method<k>/`` (seed > first: ``method<k>-seed<s>``).
    settings : DemoSettings
    studio_seed : int
        Seed of the studio's sensor noise.
    cache_root : str or Path, optional
        Where the studio sequences live (default: the user cache).
    progress : callable, optional
        ``progress(label, done, total)`` for frames rendered and tracked.
    """
    out = Path(out_dir)
    log.info("studio: rendering the S2-like sequence, or reusing it from the cache ...")
    folders = synthesize_default(
        cache_root,
        clips=settings.clips,
        seed=studio_seed,
        max_frames=settings.max_frames,
        record=False,
        progress=progress,
    )
    base = _base_config(settings)
    rows, recordings, figures = [], [], []
    for clip, folder in zip(settings.clips, folders, strict=True):
        n = SequenceFolder(folder).n_frames
        recording = out / f"{clip}.rrd"
        sink = _open_sink(recording, base)
        kinds_recorded: set[str] = set()
        try:
            for k, method in enumerate(METHODS):
                kind, slug = method.silhouettes, method.slug
                for seed in settings.seeds:
                    config = _method_config(base, seed, method)
                    first_seed = seed == settings.seeds[0]
                    _aim_sink(
                        sink,
                        slug,
                        images_and_truth=k == 0 and first_seed,
                        silhouettes=first_seed and kind not in kinds_recorded,
                    )
                    kinds_recorded.add(kind)
                    run_dir = out / clip / (slug if first_seed else f"{slug}-seed{seed}")
                    result = run_track(
                        folder,
                        run_dir,
                        config,
                        force=True,
                        recorder=sink if first_seed else None,
                        console=False,
                        progress=_labelled(progress, f"{clip} {slug}"),
                    )
                    rows += _error_rows(run_dir, clip, method.label, seed)
                    log.info(
                        "%s %s seed %d: mean 3-D error %.1f mm (%d frames, %.1f s)",
                        clip, method.label, seed, result.mean_error_3d_mm, n, result.seconds,
                    )  # fmt: skip
        finally:
            sink.keep_open = False
            sink.close()
        recordings.append(recording)
        errors = pd.DataFrame(rows)
        figure = out / f"error_{clip}.png"
        error_figure(errors, clip, figure)
        figures.append(figure)
    errors = pd.DataFrame(rows)
    atomic_write_text(out / "errors.csv", errors.to_csv(index=False, float_format="%.4f"))
    summary = _summary(errors)
    atomic_write_text(out / "summary.csv", summary.to_csv(index=False, float_format="%.2f"))
    return DemoResult(out, errors, summary, recordings, figures, list(folders))


def _base_config(settings: DemoSettings) -> TrackConfig:
    """The default tracking configuration with the demo's filter size, resolution divisor and
    frame limit."""
    base = TrackConfig()
    return replace(
        base,
        tracker=replace(
            base.tracker,
            apf=replace(base.tracker.apf, layers=settings.layers, particles=settings.particles),
            scale=settings.scale,
        ),
        run=replace(base.run, max_frames=settings.max_frames or 0),
    )


def _open_sink(recording: Path, base: TrackConfig) -> RerunSink:
    """One clip's recording, kept open over all its runs (close it with ``keep_open = False``
    and ``close()``)."""
    sink = RerunSink(
        recording,
        application_id="humantrack-demo",
        series=TRACK_SERIES,
        masks_as_png=True,
        silhouette_stages=base.output.silhouette_stages,
        compact=True,
    )
    sink.keep_open = True
    return sink


def _method_config(base: TrackConfig, seed: int, method: Method) -> TrackConfig:
    """``base`` resolved for one run: the tracker's seed, and the settings that select
    ``method`` (:meth:`~humantrack.config.Method.overrides`: the paper's filter for methods
    1-3)."""
    return resolve(apply_overrides(base, [method.overrides(), {"run": {"seed": seed}}]))


def _aim_sink(sink: RerunSink, slug: str, *, images_and_truth: bool, silhouettes: bool) -> None:
    """Point the recording at one method's entities (``world/<slug>``, ``metrics/.../<slug>``)
    and say whether this run also records the shared images and ground truth, and its kind of
    silhouettes."""
    sink.estimate_name, sink.scalar_group = slug, slug
    sink.record_images = sink.record_truth = images_and_truth
    sink.record_silhouettes = silhouettes


def _labelled(
    progress: Callable[[str, int, int], None] | None, label: str
) -> Callable[[str, int, int], None] | None:
    """``run_track``'s ``progress(stage, done, total)`` reported as ``progress(label, done,
    total)``; None without a callback."""
    return None if progress is None else (lambda _, d, t, lab=label: progress(lab, d, t))


def _error_rows(run_dir: Path, clip: str, method: str, seed: int) -> list[dict]:
    """One row (clip, method, seed, frame, error_mm) per frame of a run's ``metrics.csv``."""
    metrics = pd.read_csv(run_dir / "metrics.csv")
    return [
        {
            "clip": clip,
            "method": method,
            "seed": seed,
            "frame": int(f),
            "error_mm": e,
        }
        for f, e in zip(metrics["frame"], metrics["error_3d_mm"], strict=True)
    ]


def _summary(errors: pd.DataFrame) -> pd.DataFrame:
    """Per clip and method: the mean over seeds of each run's mean 3-D error (``mean_mm``), the
    number of seeds, the standard deviation over every frame of every seed (``std_mm``) and
    the number of frames."""
    per_run = errors.groupby(["clip", "method", "seed"], sort=False).error_mm.mean()
    per_frame_count = errors.groupby(["clip", "method"], sort=False).frame.nunique()
    summary = (
        per_run.groupby(["clip", "method"], sort=False)
        .agg(["mean", "count"])
        .rename(columns={"mean": "mean_mm", "count": "seeds"})
    )
    frame_std = errors.groupby(["clip", "method"], sort=False).error_mm.std()
    summary["std_mm"] = frame_std
    summary["frames"] = per_frame_count
    return summary.reset_index()
