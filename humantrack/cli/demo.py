"""``humantrack demo``: the paper's three methods and method 4 on the bundled clips
(:mod:`humantrack.jobs.demo`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack.cli.argtypes import clip_list, non_negative_int, positive_int
from humantrack.progress import Progress

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``demo`` command and its options to the subcommands ``sub``."""
    demo = sub.add_parser(
        "demo",
        help="run the main job on the bundled data",
        description=(
            "Film the bundled CMU subject-02 clips in the synthetic studio (cached after the "
            "first run), extract baseline and improved silhouettes, track every clip with the "
            "three methods of the paper's experiment (baseline + equal fusion, improved + equal, "
            "improved + view adaptive) and humantrack's method 4 (improved + adaptive + its "
            "search) from the first frame's true state, print the 3-D errors, "
            "and write one .rrd per clip, error-curve PNGs, errors.csv, summary.csv and a run "
            "folder per clip and method. Default: walk and jog, every frame, 5 layers x 200 "
            "particles, one seed (a few minutes on 2 cores). --quick: 20 jog frames, 3 layers x "
            "60 particles (under a minute)."
        ),
    )
    demo.set_defaults(handler=run)
    demo.add_argument(
        "--out", type=Path, default=Path("out/demo"), help="output folder (default: out/demo)"
    )
    demo.add_argument(
        "--quick",
        action="store_true",
        help="20 frames of the jog, 3 layers x 60 particles: under a minute",
    )
    demo.add_argument(
        "--clips",
        type=clip_list,
        default=None,
        help="comma-separated clips (default: walk,jog; with --quick: jog)",
    )
    demo.add_argument(
        "--frames",
        type=positive_int,
        default=None,
        help="first N frames of each clip (default: all)",
    )
    demo.add_argument(
        "--seeds",
        type=positive_int,
        default=1,
        help="tracker seeds 0..N-1 per method (default: 1)",
    )
    demo.add_argument(
        "--studio-seed",
        type=non_negative_int,
        default=0,
        help="seed of the studio's sensor noise (default: 0)",
    )
    demo.add_argument(
        "--cache",
        type=Path,
        default=None,
        help="folder of the rendered studio sequences (default: $HUMANTRACK_CACHE or "
        "~/.cache/humantrack, under studio/s2like-seed<SEED>)",
    )


def run(args: argparse.Namespace) -> int:
    """Run the demo with the parsed options; print the summary and where the outputs are."""
    from dataclasses import replace

    from humantrack.config import METHODS
    from humantrack.jobs.demo import DEFAULT, QUICK, run_demo, summary_table
    from humantrack.progress import run_logging

    settings = QUICK if args.quick else DEFAULT
    if args.clips is not None:
        settings = replace(settings, clips=tuple(args.clips))
    if args.frames is not None:
        settings = replace(settings, max_frames=args.frames)
    settings = replace(settings, seeds=tuple(range(args.seeds)))
    frames = "every frame" if settings.max_frames is None else f"{settings.max_frames} frames"
    print(
        f"demo: {', '.join(settings.clips)} ({frames}), {settings.layers} layers x "
        f"{settings.particles} particles, silhouettes at 1/{settings.scale}, "
        f"{len(settings.seeds)} seed(s), {len(METHODS)} methods"
    )
    with run_logging(None, "info"):
        result = run_demo(
            args.out,
            settings,
            studio_seed=args.studio_seed,
            cache_root=args.cache,
            progress=Progress(),
        )
    print()
    print("Mean 3-D error (mm) +- its standard deviation over frames:")
    print(summary_table(result.summary))
    print()
    print(f"Studio sequences in {result.sequences[0].parent}")
    print(f"Outputs in {args.out.resolve()} (errors.csv, summary.csv, error_<clip>.png, runs)")
    for path in result.recordings:
        print(f"  open the recording with:  rerun {path}")
    return 0
