"""A sink that collects the per-frame scalars of a run into one CSV table."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from humantrack.fileio import atomic_write_text
from humantrack.pipeline.runner import FramePacket, RunContext

__all__ = ["ScalarTableSink"]


class ScalarTableSink:
    """Collect ``packet.data["scalars"]`` of every frame; write ``path`` as CSV on close.

    One row per frame (column ``frame``), one column per scalar name. The file is written
    atomically when the run ends, also after a failure, so the frames finished are kept.

    Parameters
    ----------
    path : str or Path
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.rows: list[dict[str, float]] = []

    def open(self, context: RunContext) -> None:
        self.rows = []

    def write(self, packet: FramePacket) -> None:
        row = {"frame": packet.index} | dict(packet.data.get("scalars", {}))
        self.rows.append(row)

    def table(self) -> pd.DataFrame:
        """The scalars collected so far."""
        return pd.DataFrame(self.rows)

    def close(self) -> None:
        if self.rows:
            atomic_write_text(self.path, self.table().to_csv(index=False, float_format="%.6g"))
