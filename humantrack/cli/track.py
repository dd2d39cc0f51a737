"""``humantrack track``: track a sequence folder into a run folder (:mod:`humantrack.jobs.track`).

Settings are resolved as defaults < ``--config`` < ``--set`` < the dedicated options. With
``--resume`` and no ``--config``, the run folder's ``config.toml`` (the resolved settings the run
was started with) takes the place of ``--config``, so a run started with any settings file
resumes without it.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from humantrack.cli.argtypes import (
    existing_file,
    existing_folder,
    non_negative_int,
    override,
    positive_int,
)
from humantrack.progress import Progress

if TYPE_CHECKING:
    from humantrack.config import TrackConfig

__all__ = ["add_parser", "run", "settings_from_args", "add_settings_options"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``track`` command and its options to the subcommands ``sub``."""
    track = sub.add_parser(
        "track",
        help="track the person in a sequence folder",
        description=(
            "Track a multi-view sequence (docs/sequence-format.md) frame by frame: silhouettes "
            "(improved chain by default), the annealed particle filter started at the first "
            "frame's ground-truth state, at its init_joints.csv markers or from its silhouettes "
            "(run.start), and errors against the ground truth when the folder has it. Writes "
            "joints.csv (15 markers, mm, anipose columns), poses.csv (the body state), "
            "views.csv (view weights and costs), joints.trc (OpenSim), metrics.csv "
            "(with ground truth), the resolved config.toml, run.toml, track.log, track.rrd and "
            "checkpoint.npz into the output folder. Settings: defaults < --config < --set < the "
            "dedicated options (see `humantrack config`)."
        ),
    )
    track.set_defaults(handler=run)
    track.add_argument(
        "sequence", type=existing_folder, metavar="SEQUENCE_DIR", help="sequence folder"
    )
    track.add_argument(
        "--out", type=Path, default=None, help="output folder (default: out/track/<sequence name>)"
    )
    add_settings_options(track)
    track.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted run in the output folder from its checkpoint (its "
        "config.toml is used unless --config is given); results equal an uninterrupted run",
    )
    track.add_argument(
        "--force", action="store_true", help="start again in a folder holding a previous run"
    )


def add_settings_options(parser: argparse.ArgumentParser) -> None:
    """The options that make a run's settings (:func:`settings_from_args` reads them)."""
    from humantrack.config import ALL_METHOD_NAMES

    parser.add_argument(
        "--config", type=existing_file, default=None, help="settings TOML (any subset)"
    )
    parser.add_argument(
        "--set",
        dest="overrides",
        type=override,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting, e.g. --set tracker.apf.particles=100 (repeatable)",
    )
    parser.add_argument(
        "--seed", type=non_negative_int, default=None, help="seed (run.seed; default 0)"
    )
    parser.add_argument(
        "--frames",
        type=positive_int,
        default=None,
        help="track only the first N frames (run.max_frames)",
    )
    parser.add_argument(
        "--method",
        choices=list(ALL_METHOD_NAMES),
        default=None,
        help="silhouettes, view fusion and search (run.silhouettes, tracker.fusion, "
        "tracker.search; default improved+adaptive+search, method 4; the paper's are the "
        "other three)",
    )
    parser.add_argument(
        "--no-record", action="store_true", help="do not write the recording (output.record)"
    )


def settings_from_args(args: argparse.Namespace, config_path: Path | None) -> TrackConfig:
    """The settings of ``track`` and ``batch``: defaults < ``config_path`` < ``--set`` < the
    dedicated options (``--seed``, ``--frames``, ``--method``, ``--no-record``)."""
    from humantrack.config import ALL_METHOD_NAMES, load_config

    overrides = list(args.overrides)
    if args.seed is not None:
        overrides.append({"run": {"seed": args.seed}})
    if args.frames is not None:
        overrides.append({"run": {"max_frames": args.frames}})
    if args.method is not None:
        overrides.append(ALL_METHOD_NAMES[args.method].overrides())
    if args.no_record:
        overrides.append({"output": {"record": False}})
    return load_config(config_path, overrides)


def run(args: argparse.Namespace) -> int:
    """Track with the parsed options; print the frames, the mean error and the recording."""
    from humantrack.jobs.track import run_track

    out = args.out if args.out is not None else Path("out/track") / args.sequence.name
    config_path = args.config
    if config_path is None and args.resume and (out / "config.toml").is_file():
        config_path = out / "config.toml"
    config = settings_from_args(args, config_path)
    result = run_track(
        args.sequence, out, config, resume=args.resume, force=args.force, progress=Progress()
    )
    print(f"{result.frames} frames in {out.resolve()}")
    if result.mean_error_3d_mm is not None:
        print(f"mean 3-D error: {result.mean_error_3d_mm:.1f} mm (metrics.csv)")
    if result.recording is not None:
        parts = sorted(Path(result.recording).parent.glob("track*.rrd"))
        shown = Path(result.recording).parent / "track*.rrd" if len(parts) > 1 else result.recording
        print(f"  open the recording with:  rerun {shown}")
    return 0
