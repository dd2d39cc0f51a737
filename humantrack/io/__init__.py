"""Files in and out: sequence folders, other capture layouts, and motion capture.

Sequence folders (``docs/sequence-format.md``): the streaming reader and its writers
(:mod:`~humantrack.io.sequence`) and the per-frame CSV tables (:mod:`~humantrack.io.tables`).
Other layouts read as sequences: HumanEva trials (:mod:`~humantrack.io.humaneva`, their mocap in
:mod:`~humantrack.io.humaneva_mocap`) and peers' folders (:mod:`~humantrack.io.peers`), written
in our format by :mod:`~humantrack.io.convert`. CMU motion capture: Acclaim ASF/AMC
(:mod:`~humantrack.io.acclaim`), retargeted onto the body (:mod:`~humantrack.io.retarget`) and
placed in the capture area (:mod:`~humantrack.io.placement`). The project's TOML files are
written by :mod:`~humantrack.io.toml_write`.

The functions ``convert`` and ``retarget`` are not re-exported here (the names would hide their
modules): import them from :mod:`humantrack.io.convert` and :mod:`humantrack.io.retarget`.

The names load on first use (a module ``__getattr__``, PEP 562), so that importing one module of
the package, as :mod:`humantrack.config` imports ``io.toml_write`` when the command line builds
its help, does not import the others (pandas, OpenCV).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from humantrack.lazy import lazy_exports

if TYPE_CHECKING:  # the names of __all__ for type checkers and editors; see __getattr__
    from humantrack.io.acclaim import (
        AmcMotion,
        AsfSkeleton,
        MocapPositions,
        joint_positions,
        load_cmu_clip,
        read_amc,
        read_asf,
        resample,
    )
    from humantrack.io.convert import open_any
    from humantrack.io.humaneva import humaneva_trials, open_humaneva, read_ofs
    from humantrack.io.humaneva_mocap import HEAD_LENGTH_MM, read_mocap_mat
    from humantrack.io.peers import match_sources, open_peer_folder, read_easymocap_calibration
    from humantrack.io.placement import place_in_capture_area
    from humantrack.io.retarget import RetargetResult, cmu_targets, estimate_stature, fit_points
    from humantrack.io.sequence import (
        VIDEO_EXTENSIONS,
        FrameSource,
        MultiViewFrame,
        Sequence,
        SequenceInfo,
        frame_file_name,
        read_shape_toml,
        write_sequence_info,
        write_shape_toml,
    )
    from humantrack.io.tables import (
        joint_columns,
        read_joints_csv,
        read_states_csv,
        write_joints_csv,
        write_states_csv,
    )

__all__ = [
    "HEAD_LENGTH_MM",
    "VIDEO_EXTENSIONS",
    "AmcMotion",
    "AsfSkeleton",
    "FrameSource",
    "MocapPositions",
    "MultiViewFrame",
    "RetargetResult",
    "Sequence",
    "SequenceInfo",
    "cmu_targets",
    "estimate_stature",
    "fit_points",
    "frame_file_name",
    "humaneva_trials",
    "joint_columns",
    "joint_positions",
    "load_cmu_clip",
    "match_sources",
    "open_any",
    "open_humaneva",
    "open_peer_folder",
    "place_in_capture_area",
    "read_amc",
    "read_asf",
    "read_easymocap_calibration",
    "read_joints_csv",
    "read_mocap_mat",
    "read_ofs",
    "read_shape_toml",
    "read_states_csv",
    "resample",
    "write_joints_csv",
    "write_sequence_info",
    "write_shape_toml",
    "write_states_csv",
]

#: The module of every name of ``__all__``, imported on first use of one of its names.
_EXPORTS = {
    "acclaim": (
        "AmcMotion",
        "AsfSkeleton",
        "MocapPositions",
        "joint_positions",
        "load_cmu_clip",
        "read_amc",
        "read_asf",
        "resample",
    ),
    "convert": ("open_any",),
    "humaneva": ("humaneva_trials", "open_humaneva", "read_ofs"),
    "humaneva_mocap": ("HEAD_LENGTH_MM", "read_mocap_mat"),
    "peers": ("match_sources", "open_peer_folder", "read_easymocap_calibration"),
    "placement": ("place_in_capture_area",),
    "retarget": ("RetargetResult", "cmu_targets", "estimate_stature", "fit_points"),
    "sequence": (
        "VIDEO_EXTENSIONS",
        "FrameSource",
        "MultiViewFrame",
        "Sequence",
        "SequenceInfo",
        "frame_file_name",
        "read_shape_toml",
        "write_sequence_info",
        "write_shape_toml",
    ),
    "tables": (
        "joint_columns",
        "read_joints_csv",
        "read_states_csv",
        "write_joints_csv",
        "write_states_csv",
    ),
}


__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
