"""``humantrack batch``: track every trial of a session folder (:mod:`humantrack.jobs.batch`).

Serial by default; ``--workers N`` runs the trials on a local Dask cluster of N processes and
``--scheduler tcp://HOST:8786`` on an existing one (:mod:`humantrack.pipeline.executor`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack.cli.argtypes import existing_folder, non_negative_int
from humantrack.cli.track import add_settings_options, settings_from_args
from humantrack.progress import Progress

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``batch`` command and its options to the subcommands ``sub``."""
    batch = sub.add_parser(
        "batch",
        help="track every trial of a session folder",
        description=(
            "Find every trial under a session folder (our sequence folders, and the layouts "
            "convert reads with videos/, such as a Pose2Sim session whose trials share one "
            "calibration/ folder), track each into OUT/<trial>/ with the outputs of track, and "
            "write OUT/batch.csv: trial, frames, status, time, mean error or agreement with a "
            "peer's pose-3d/ keypoints, and the message of any trial that failed. A failed "
            "trial does not stop the others."
        ),
    )
    batch.set_defaults(handler=run)
    batch.add_argument("session", type=existing_folder, metavar="SESSION_DIR", help="session")
    batch.add_argument(
        "--out", type=Path, default=None, help="output folder (default: out/batch/<session>)"
    )
    add_settings_options(batch)
    batch.add_argument(
        "--resume",
        action="store_true",
        help="skip the trials already complete and resume the half-done ones from their "
        "checkpoints",
    )
    batch.add_argument(
        "--force", action="store_true", help="track every trial again, replacing its run"
    )
    batch.add_argument(
        "--share-backgrounds",
        action="store_true",
        help="without plates, let every trial's background use the session's other trials "
        "filmed by the same cameras (silhouette.background.other_trials)",
    )
    batch.add_argument(
        "--workers",
        type=non_negative_int,
        default=0,
        help="run the trials on a local Dask cluster of N worker processes (default 0: "
        'serially in this process; needs pip install "humantrack[cluster]")',
    )
    batch.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the trials on the Dask cluster at ADDRESS, e.g. tcp://HOST:8786",
    )


def run(args: argparse.Namespace) -> int:
    """Run the batch; print the summary table and where it is."""
    from humantrack.jobs.batch import batch
    from humantrack.pipeline.executor import make_executor

    out = args.out if args.out is not None else Path("out/batch") / args.session.resolve().name
    config = settings_from_args(args, args.config)
    executor = make_executor(args.workers, args.scheduler)
    try:
        table = batch(
            args.session,
            out,
            config,
            executor,
            resume=args.resume,
            force=args.force,
            progress=Progress(unit="trials"),
            report=print,
            share_backgrounds=args.share_backgrounds,
        )
    finally:
        executor.close()
    print(table.to_string(index=False, na_rep="-"))
    print(f"summary: {(out / 'batch.csv').resolve()}")
    failed = int((table["status"] == "failed").sum())
    return 1 if failed else 0
