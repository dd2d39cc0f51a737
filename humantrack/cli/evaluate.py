"""``humantrack evaluate``: recompute the errors of a run folder (:mod:`humantrack.jobs.track`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack.cli.argtypes import existing_folder

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``evaluate`` command and its options to the subcommands ``sub``."""
    ev = sub.add_parser(
        "evaluate",
        help="recompute and print the errors of a run folder",
        description=(
            "Recompute the HumanEva 3-D error (mm) and 2-D error per view (px) of a run folder's "
            "joints.csv against the ground truth of the sequence it tracked (named in its "
            "run.toml), print a summary and rewrite metrics.csv."
        ),
    )
    ev.set_defaults(handler=run)
    ev.add_argument(
        "run", type=existing_folder, metavar="RUN_DIR", help="a folder written by `track`"
    )
    ev.add_argument("--no-write", action="store_true", help="print only; keep metrics.csv")
    ev.add_argument(
        "--reference",
        type=Path,
        default=None,
        metavar="PEER",
        help="instead of the ground truth, compare with a peer's 3-D keypoints (a Pose2Sim .trc, "
        "an anipose .csv, or a trial folder with one in pose-3d/): agreement per marker and frame, "
        "raw and with each marker's constant offset removed, into reference_*.csv and "
        "reference.rrd; the peer is another estimate, not ground truth",
    )


def run(args: argparse.Namespace) -> int:
    """Evaluate the run folder; print the summary."""
    from humantrack.jobs.evaluate import evaluate_run

    if args.reference is not None:
        from humantrack.jobs.reference import compare_with_reference

        print(compare_with_reference(args.run, args.reference, write=not args.no_write).summary)
        return 0
    result = evaluate_run(args.run, write=not args.no_write)
    print(result.summary)
    return 0
