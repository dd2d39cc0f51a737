"""``humantrack check``: check a sequence folder's calibration against its frames
(:mod:`humantrack.jobs.check`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack.cli.argtypes import existing_folder, positive_int

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``check`` command and its options to the subcommands ``sub``."""
    chk = sub.add_parser(
        "check",
        help="check a sequence folder's calibration against its frames",
        description=(
            "Report per camera the frames' size against the calibration, the frame count, where "
            "the capture-volume centre (nearest point to every optical axis) and a floor grid "
            "(z = 0, 500 mm squares) project, and, with background plates, whether the camera "
            "sees a person (foreground share on a few frames); per pair of cameras their "
            "distance and the angle between their axes; and the units (cameras millimetres or "
            "kilometres apart fail). Exits with status 1 when a check fails."
        ),
    )
    chk.set_defaults(handler=run)
    chk.add_argument(
        "sequence", type=existing_folder, metavar="SEQUENCE_DIR", help="sequence folder"
    )
    chk.add_argument(
        "--out",
        type=Path,
        default=None,
        help="write an overlay PNG per camera (<camera>_check.png: first frame, floor grid, "
        "world axes, capture-volume centre) into this folder",
    )
    chk.add_argument(
        "--rrd",
        type=Path,
        default=None,
        help="write a Rerun recording with the camera frustums and first frames to this file",
    )
    chk.add_argument(
        "--foreground-frames",
        type=positive_int,
        default=5,
        help="frames per camera for the person test when background plates exist (default: 5)",
    )


def run(args: argparse.Namespace) -> int:
    """Check the sequence; print the report; 1 when a check fails."""
    from humantrack.jobs.check import check_sequence, format_report, write_overlays

    report = check_sequence(args.sequence, foreground_frames=args.foreground_frames)
    print(format_report(report))
    if args.out is not None:
        for path in write_overlays(report, args.out):
            print(f"  overlay: {path}")
    if args.rrd is not None:
        from humantrack.record.frustums import record_check

        record_check(report, args.rrd)
        print(f"  open the recording with:  rerun {args.rrd}")
    return 0 if report.ok else 1
