"""Jobs around the synthetic studio: render the default S2-like sequence, record a sequence.

Each job is one library call for the command line and the ``pipelines/`` scripts.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path

from humantrack.camera import Camera
from humantrack.datasets import CMU_CLIPS, default_sequence_root
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.pipeline.runner import RunContext, Runner, RunSummary
from humantrack.pipeline.stages import sequence_packets
from humantrack.record.rerun_sink import RerunSink
from humantrack.render.studio import StudioConfig, synthesize_clip

__all__ = ["record_sequence", "synthesize_default"]


def record_sequence(
    sequence_dir: str | Path, rrd_path: str | Path, max_frames: int | None = None
) -> RunSummary:
    """Record a sequence folder to ``rrd_path``: the rig, every camera's frames, the ground-truth
    person and cast-shadow masks and the ground-truth skeleton, on the ``frame`` timeline."""
    seq = SequenceFolder(sequence_dir)
    context = RunContext(seq.info.name, seq.cameras, seq.info.fps, seq.n_frames)
    return Runner(
        context,
        sequence_packets(seq, stop=max_frames),
        sinks=[RerunSink(rrd_path, application_id="humantrack-studio", record_silhouettes=False)],
    ).run()


def synthesize_default(
    out_root: str | Path | None = None,
    clips: Sequence[str] = tuple(CMU_CLIPS),
    seed: int = 0,
    max_frames: int | None = None,
    config: StudioConfig | None = None,
    cameras: Sequence[Camera] | None = None,
    force: bool = False,
    record: bool = True,
    progress: Callable[[str, int, int], None] | None = None,
) -> list[Path]:
    """Render (or reuse from the cache) the default S2-like sequence: one folder per clip.

    Parameters
    ----------
    out_root : str or Path, optional
        Default :func:`~humantrack.datasets.default_sequence_root` for ``seed``.
    clips : sequence of str
        Bundled clips, default walk, jog and balance.
    seed : int
        Seed of the sensor noise.
    max_frames : int, optional
        Shorter sequences (tests, quick looks).
    config : StudioConfig, optional
    cameras : sequence of Camera, optional
        The rig; default :func:`~humantrack.camera.humaneva_like_rig`.
    force : bool
        Re-render even if cached.
    record : bool
        Also write ``studio.rrd`` in each clip folder (skipped when it is newer than the clip).
    progress : callable, optional
        ``progress(clip, frames_done, frames_total)``.

    Returns
    -------
    list of Path
        The sequence folders, in ``clips`` order.
    """
    root = default_sequence_root(seed) if out_root is None else Path(out_root)
    done = []
    for clip in clips:
        report = None if progress is None else (lambda i, n, c=clip: progress(c, i, n))
        folder = synthesize_clip(
            clip,
            root,
            config=config,
            seed=seed,
            cameras=cameras,
            max_frames=max_frames,
            force=force,
            progress=report,
        )
        rrd = folder / "studio.rrd"
        stamp = folder / "sequence.toml"
        if record and (not rrd.is_file() or rrd.stat().st_mtime < stamp.stat().st_mtime):
            partial = rrd.with_suffix(".rrd.partial")
            record_sequence(folder, partial)
            os.replace(partial, rrd)
        done.append(folder)
    return done
