"""What a run records: the sinks the frame-by-frame runner writes into.

The Rerun recording (:mod:`~humantrack.record.rerun_sink`, its default layout in
:mod:`~humantrack.record.blueprint`) and the rig's cameras as frustums for
``humantrack check --rrd`` (:mod:`~humantrack.record.frustums`), the run folder's tables and
checkpoints (:mod:`~humantrack.record.run_folder`) and a CSV of per-frame scalars
(:mod:`~humantrack.record.scalar_table`). Only this package talks to Rerun, so importing it
imports ``rerun`` (a few seconds); code that must not wait for it imports the package lazily.
"""

from humantrack.record.blueprint import TRACK_SERIES, default_blueprint
from humantrack.record.frustums import log_camera, log_camera_frustums, record_check
from humantrack.record.rerun_sink import PART_COLORS, RerunSink, compact_recording
from humantrack.record.run_folder import RunFolderSink
from humantrack.record.scalar_table import ScalarTableSink

__all__ = [
    "PART_COLORS",
    "TRACK_SERIES",
    "RerunSink",
    "RunFolderSink",
    "ScalarTableSink",
    "compact_recording",
    "default_blueprint",
    "log_camera",
    "log_camera_frustums",
    "record_check",
]
