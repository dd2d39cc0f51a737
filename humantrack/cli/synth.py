"""``humantrack synth``: film the bundled clips in the synthetic studio
(:mod:`humantrack.jobs.studio`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack.cli.argtypes import clip_list, existing_file, non_negative_int, positive_int
from humantrack.progress import Progress

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``synth`` command and its options to the subcommands ``sub``."""
    synth = sub.add_parser(
        "synth",
        help="render the default S2-like studio sequence (cached)",
        description=(
            "Film the bundled CMU clips in the synthetic capture studio with the default "
            "HumanEva-II-like rig: compressed video per camera, background plates, calibration, "
            "person and cast-shadow masks, ground-truth joints and body states, one sequence "
            "folder per clip (docs/sequence-format.md). Finished clips with the same settings "
            "are reused; a studio.rrd recording is written beside each."
        ),
    )
    synth.set_defaults(handler=run)
    synth.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder, one sub-folder per clip (default: the cache, "
        "$HUMANTRACK_CACHE or ~/.cache/humantrack, under studio/s2like-seed<SEED>)",
    )
    synth.add_argument(
        "--clips",
        type=clip_list,
        default=["walk", "jog", "balance"],
        help="comma-separated clips to render (default: walk,jog,balance)",
    )
    synth.add_argument(
        "--seed", type=non_negative_int, default=0, help="seed of the sensor noise (default: 0)"
    )
    synth.add_argument(
        "--frames",
        type=positive_int,
        default=None,
        help="render only the first N frames of each clip",
    )
    synth.add_argument(
        "--config",
        type=existing_file,
        default=None,
        help="studio settings TOML (any subset of room, light, person, sensor, plates)",
    )
    synth.add_argument(
        "--calibration",
        type=existing_file,
        default=None,
        help="film with the cameras of this anipose/Pose2Sim calibration TOML instead of the "
        "default HumanEva-II-like rig (image sizes must be even)",
    )
    synth.add_argument("--force", action="store_true", help="re-render even if cached")
    synth.add_argument(
        "--no-record", action="store_true", help="do not write the studio.rrd recordings"
    )


def run(args: argparse.Namespace) -> int:
    """Render the clips with the parsed options; print the sequence folders."""
    from humantrack.camera import read_calibration_toml
    from humantrack.jobs.studio import synthesize_default
    from humantrack.render.studio import StudioConfig

    config = StudioConfig.read(args.config) if args.config else None
    cameras = read_calibration_toml(args.calibration) if args.calibration else None
    folders = synthesize_default(
        args.out,
        clips=args.clips,
        seed=args.seed,
        max_frames=args.frames,
        config=config,
        cameras=cameras,
        force=args.force,
        record=not args.no_record,
        progress=Progress(),
    )
    for folder in folders:
        print(f"{folder.name}: {folder}")
        if not args.no_record:
            print(f"  open the recording with:  rerun {folder / 'studio.rrd'}")
    return 0
