"""Silhouette jobs: the measured table over the default sequence, and real footage.

:func:`silhouette_report` scores every stage and peer on the studio's S2-like clips
(:mod:`humantrack.jobs.silhouette_scores`) and writes the table as CSV and Markdown;
:func:`silhouettes_of_video` runs the improved chain on a real video that has no background
plates (the background is estimated from the video itself:
:mod:`~humantrack.silhouette.plate_free`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from humantrack.datasets import CMU_CLIPS, data_dir
from humantrack.errors import InputError
from humantrack.fileio import atomic_write_text
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.jobs.silhouette_scores import SHADOW_STAGES, STAGES, ClipScores, evaluate_sequence
from humantrack.jobs.studio import synthesize_default
from humantrack.pipeline.runner import RunContext, Runner
from humantrack.pipeline.stages import SilhouetteStage, calibrated_backgrounds, sequence_packets
from humantrack.record.rerun_sink import RerunSink
from humantrack.silhouette.chain import ViewBackground, improved_silhouette
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.plate_free import (
    PlateFreeBackground,
    background_without_plates,
    sample_indices,
)

__all__ = [
    "bundled_video",
    "read_video",
    "silhouettes_of_video",
    "record_silhouettes",
    "silhouette_report",
    "scores_table",
    "VideoSilhouettes",
]


def bundled_video() -> Path:
    """The bundled real clip (first 120 frames of OpenCV's ``vtest.avi``)."""
    return data_dir() / "video" / "vtest_first120.avi"


def read_video(path: str | Path, stop: int | None = None) -> Iterator[np.ndarray]:
    """RGB frames (H, W, 3) uint8 of a video file, streamed."""
    path = Path(path)
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise InputError("cannot open the video", path=path)
    try:
        i = 0
        while stop is None or i < stop:
            ok, frame = cap.read()
            if not ok:
                break
            yield np.ascontiguousarray(frame[:, :, ::-1])
            i += 1
    finally:
        cap.release()


@dataclass(frozen=True)
class VideoSilhouettes:
    """Improved silhouettes of a real video: (T, H, W) bool masks, the background used and
    what its estimate did (:class:`~humantrack.silhouette.plate_free.PlateFreeBackground`,
    whose ``unknown`` mask flags the pixels never seen uncovered)."""

    masks: np.ndarray
    background: ViewBackground
    estimate: PlateFreeBackground | None = None


def silhouettes_of_video(
    path: str | Path,
    config: SilhouetteConfig | None = None,
    max_frames: int | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> VideoSilhouettes:
    """Run the improved chain on a video without plates (``config.background.without_plates``).

    Parameters
    ----------
    path : str or Path
        Any video OpenCV decodes.
    config : SilhouetteConfig, optional
    max_frames : int, optional
    progress : callable, optional
        ``progress(label, done, total)`` while the background is estimated
        (``"background"``) and while the frames are segmented (``"silhouettes"``).

    Returns
    -------
    VideoSilhouettes
    """
    config = SilhouetteConfig() if config is None else config
    frames = list(read_video(path, max_frames))
    if not frames:
        raise InputError("the video has no frames", path=path)
    indices = sample_indices(len(frames), config.background)
    estimate = background_without_plates(
        np.stack([frames[i] for i in indices]), config, progress=progress
    )
    background = estimate.view()
    masks = np.empty((len(frames), *frames[0].shape[:2]), dtype=bool)
    for t, frame in enumerate(frames):
        masks[t] = improved_silhouette(frame, background, config).silhouette
        if progress is not None:
            progress("silhouettes", t + 1, len(frames))
    return VideoSilhouettes(masks, background, estimate)


def scores_table(results: Sequence[ClipScores]) -> pd.DataFrame:
    """One row per clip and stage: precision, recall, F; shadow rates on the shadow rows."""
    rows = []
    for r in results:
        for stage, s in r.stages.items():
            rows.append(
                {
                    "clip": r.name,
                    "stage": stage,
                    "precision": s.precision,
                    "recall": s.recall,
                    "f_measure": s.f_measure,
                    "ms_per_view_frame": 1e3 * r.seconds_per_view_frame.get(stage, float("nan")),
                }
            )
        for stage, sh in r.shadows.items():
            rows.append(
                {
                    "clip": r.name,
                    "stage": f"shadow:{stage}",
                    "shadow_detection": sh.detection_rate,
                    "shadow_discrimination": sh.discrimination_rate,
                }
            )
    return pd.DataFrame(rows)


def _markdown(results: Sequence[ClipScores]) -> str:
    lines = [
        "| clip | " + " | ".join(STAGES) + " | eq. 6 shadow eta / xi | MOG2 shadow eta / xi |",
        "|---|" + "---|" * (len(STAGES) + 2),
    ]
    for r in results:
        cells = [f"{r.stages[s].f_measure:.3f}" if s in r.stages else "" for s in STAGES]
        sh = [
            f"{r.shadows[s].detection_rate:.3f} / {r.shadows[s].discrimination_rate:.3f}"
            for s in SHADOW_STAGES
        ]
        lines.append(f"| {r.name} | " + " | ".join(cells + sh) + " |")
    return "\n".join(lines) + "\n"


def record_silhouettes(
    sequence_dir: str | Path,
    rrd_path: str | Path,
    config: SilhouetteConfig | None = None,
    max_frames: int | None = None,
) -> None:
    """Record every silhouette stage of a sequence: per view and frame the image, the eq. 5
    foreground, the shadow mask, the level-set contour, the baseline and final silhouettes,
    and (with ground truth) the per-stage F-measure as time series."""
    config = SilhouetteConfig() if config is None else config
    seq = SequenceFolder(sequence_dir)
    backgrounds = calibrated_backgrounds(seq, config)
    stage = SilhouetteStage(backgrounds, config, seq.camera_names, calibrated=seq.cameras)
    Runner(
        RunContext(seq.info.name, seq.cameras, seq.info.fps, seq.n_frames),
        sequence_packets(seq, stop=max_frames),
        stages=[stage],
        sinks=[RerunSink(rrd_path, application_id="humantrack-silhouettes")],
    ).run()


def silhouette_report(
    out_dir: str | Path,
    clips: Sequence[str] = tuple(CMU_CLIPS),
    seed: int = 0,
    max_frames: int | None = None,
    cache_root: str | Path | None = None,
    config: SilhouetteConfig | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    record_frames: int = 0,
) -> list[ClipScores]:
    """Score every stage and peer on the studio clips; write ``silhouettes.csv`` and ``.md``,
    and with ``record_frames`` > 0 a ``<clip>.rrd`` of that many frames of every clip."""
    out_dir = Path(out_dir)
    folders = synthesize_default(
        cache_root, clips=clips, seed=seed, max_frames=max_frames, record=False, progress=progress
    )
    if record_frames > 0:
        for clip, folder in zip(clips, folders, strict=True):
            record_silhouettes(folder, out_dir / f"{clip}.rrd", config, record_frames)
    results = [evaluate_sequence(f, config, progress=progress) for f in folders]
    atomic_write_text(out_dir / "silhouettes.csv", scores_table(results).to_csv(index=False))
    atomic_write_text(out_dir / "silhouettes.md", _markdown(results))
    return results
