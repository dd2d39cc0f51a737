"""``humantrack silhouettes``: score the silhouette chains on the studio clips, or run the
improved chain on a video (:mod:`humantrack.jobs.silhouettes`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack.cli.argtypes import (
    clip_list,
    existing_file,
    non_negative_int,
    positive_int,
    video_source,
)
from humantrack.progress import Progress

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``silhouettes`` command and its options to the subcommands ``sub``."""
    sil = sub.add_parser(
        "silhouettes",
        help="measure the silhouette chains on the studio sequence (or run on a video)",
        description=(
            "Extract baseline and improved silhouettes (paper section 2.2) of the default "
            "S2-like studio sequence, score every stage and the peers (OpenCV MOG2 and KNN, "
            "scikit-image morphological Chan-Vese) against the true masks, and write "
            "silhouettes.csv and silhouettes.md. With --video, run the improved chain on a "
            "real video without plates and write its masks as PNG files."
        ),
    )
    sil.set_defaults(handler=run)
    sil.add_argument("--out", type=Path, default=Path("out/silhouettes"), help="output folder")
    sil.add_argument(
        "--clips",
        type=clip_list,
        default=["walk", "jog", "balance"],
        help="comma-separated studio clips (default: walk,jog,balance)",
    )
    sil.add_argument(
        "--frames", type=positive_int, default=None, help="first N frames of each clip only"
    )
    sil.add_argument(
        "--seed", type=non_negative_int, default=0, help="seed of the studio noise (default: 0)"
    )
    sil.add_argument(
        "--cache", type=Path, default=None, help="folder of the studio sequences (default: cache)"
    )
    sil.add_argument(
        "--config",
        type=existing_file,
        default=None,
        help="silhouette settings TOML: [background], [shadow], [levelset], [cleanup] tables",
    )
    sil.add_argument(
        "--record-frames",
        type=non_negative_int,
        default=60,
        help="record this many frames of every clip to <clip>.rrd in the output folder, with "
        "every stage per view (default: 60; 0 for none)",
    )
    sil.add_argument(
        "--video",
        type=video_source,
        default=None,
        help="run on this video instead ('bundled' for the bundled real clip)",
    )


def run(args: argparse.Namespace) -> int:
    """Score the chains (or run on the video) with the parsed options; print the results."""
    import cv2

    from humantrack.jobs.silhouettes import bundled_video, silhouette_report, silhouettes_of_video
    from humantrack.silhouette.config import SilhouetteConfig

    config = SilhouetteConfig.read(args.config) if args.config else SilhouetteConfig()
    if args.video is not None:
        path = bundled_video() if args.video == "bundled" else args.video
        result = silhouettes_of_video(path, config, max_frames=args.frames, progress=Progress())
        folder = args.out / "masks"
        folder.mkdir(parents=True, exist_ok=True)
        for old in folder.glob("[0-9][0-9][0-9][0-9][0-9][0-9].png"):
            old.unlink()  # masks of an earlier run: the folder holds this video's masks only
        for i, mask in enumerate(result.masks):
            cv2.imwrite(str(folder / f"{i:06d}.png"), mask.astype("uint8") * 255)
        cover = result.masks.mean(axis=(1, 2))
        source = result.background.model.source
        print(f"{path}: {len(result.masks)} frames, background from the {source}")
        if result.estimate is not None:
            print(f"background: {result.estimate.summary()}")
        print(
            f"foreground share per frame: min {cover.min():.3f}, mean {cover.mean():.3f}, "
            f"max {cover.max():.3f}"
        )
        print(f"masks in {folder.resolve()}")
        return 0
    results = silhouette_report(
        args.out,
        clips=args.clips,
        seed=args.seed,
        max_frames=args.frames,
        cache_root=args.cache,
        config=config,
        progress=Progress(),
        record_frames=args.record_frames,
    )
    print((args.out / "silhouettes.md").read_text())
    for r in results:
        print(f"{r.name}: baseline log10 delta per camera {r.log10_delta_baseline}")
    print(f"tables in {args.out.resolve()}")
    if args.record_frames > 0:
        for clip in args.clips:
            print(f"  open the recording with:  rerun {args.out / (clip + '.rrd')}")
    return 0
