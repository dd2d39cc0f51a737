"""The sink that writes a tracking run's per-frame tables and checkpoints (resumable runs).

Every frame it appends one row to each table of :class:`humantrack.pipeline.tables.RunTables`; every
``every`` frames (and at the last frame) it makes the tables durable and saves a checkpoint
(:mod:`humantrack.pipeline.checkpoint`) holding the filter state after that frame and the tables'
sizes.
The checkpoint is written after the rows it covers, atomically, so a crash at any moment leaves a
checkpoint whose tables hold at least its rows; resuming cuts them back to exactly those rows.

Packet entries it reads: ``est_markers`` (15, 3), ``est_state`` (D,), ``estimate`` (its
``theta`` and ``view_costs``, (K,), and its confidence ``cost``, ``explained_share`` and
``lost``), ``restarted`` (bool, from the tracker stage) and, for ``metrics.csv``, ``errors``
((K + 1,), from :class:`humantrack.pipeline.stages.PoseErrorStage`; frames without it get NaN).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from humantrack.pipeline.checkpoint import Checkpoint, save_checkpoint
from humantrack.pipeline.runner import FramePacket, RunContext
from humantrack.pipeline.tables import RunTables

__all__ = ["RunFolderSink"]


class RunFolderSink:
    """Append the per-frame tables of a run and checkpoint it.

    Parameters
    ----------
    tables : RunTables
    checkpoint_path : Path
    state : callable
        Returns the tracker's :meth:`~humantrack.tracking.tracker.BodyTracker.state_dict` after
        the frame just written.
    fingerprint : str
        Stored in every checkpoint.
    every : int
        Checkpoint every N frames.
    last_frame : int
        Index of the run's last frame (always checkpointed).
    sizes : dict of str to int, optional
        Table sizes of the checkpoint a resumed run starts from (None: new tables).
    on_checkpoint : callable, optional
        ``on_checkpoint(frames_done)`` after every checkpoint (the run's ``run.toml``).
    """

    def __init__(
        self,
        tables: RunTables,
        checkpoint_path: str | Path,
        state: Callable[[], dict[str, Any]],
        fingerprint: str,
        every: int = 1,
        last_frame: int = -1,
        sizes: dict[str, int] | None = None,
        on_checkpoint: Callable[[int], None] | None = None,
    ) -> None:
        self.tables = tables
        self.checkpoint_path = Path(checkpoint_path)
        self.state = state
        self.fingerprint = fingerprint
        self.every = max(int(every), 1)
        self.last_frame = last_frame
        self.sizes = sizes
        self.on_checkpoint = on_checkpoint

    def open(self, context: RunContext) -> None:
        self.tables.open(self.sizes)

    def write(self, packet: FramePacket) -> None:
        t = packet.index
        est = packet.data["estimate"]
        restarted = bool(packet.data.get("restarted", False))
        confidence = [est.cost, est.explained_share, float(est.lost), float(restarted)]
        self.tables.append("joints", t, np.append(packet.data["est_markers"], confidence))
        self.tables.append("poses", t, np.append(packet.data["est_state"], confidence))
        self.tables.append("views", t, np.concatenate([est.theta, est.view_costs]))
        if "metrics" in self.tables.tables:
            n = len(self.tables.tables["metrics"].columns)
            errors = packet.data.get("errors")
            self.tables.append("metrics", t, np.full(n, np.nan) if errors is None else errors)
        if (t + 1) % self.every == 0 or t == self.last_frame:
            sizes = self.tables.sync()
            save_checkpoint(
                self.checkpoint_path, Checkpoint(t + 1, sizes, self.state(), self.fingerprint)
            )
            if self.on_checkpoint is not None:
                self.on_checkpoint(t + 1)

    def close(self) -> None:
        self.tables.close()
