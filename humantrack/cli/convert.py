"""``humantrack convert``: write a HumanEva trial or a peer layout as a sequence folder
(:func:`humantrack.io.convert.convert`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack.cli.argtypes import existing_folder, frame_range, length_unit, name_list

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``convert`` command and its options to the subcommands ``sub``."""
    conv = sub.add_parser(
        "convert",
        help="write a HumanEva trial or a peer folder as a sequence folder",
        description=(
            "Read SRC in one of the layouts below and write it as a humantrack sequence folder "
            "DST (docs/sequence-format.md): sequence.toml, calibration.toml, one video per "
            "camera (copied when used whole, else re-encoded as MJPG; PNG frames with "
            "--images), background plates and, for HumanEva, the 15 ground-truth markers per "
            "frame from the mocap with the toolbox's synchronisation. Written to DST.partial, "
            "renamed to DST when complete, then opened again to check it. Layouts: humaneva (a "
            "subject folder such as HumanEva_II/S2, docs/humaneva-layout.md), anipose (videos "
            "or image folders with an anipose/Pose2Sim/FreeMoCap calibration TOML), easymocap "
            "(intri.yml and extri.yml), humantrack (a sequence folder; re-written). See "
            "docs/other-layouts.md."
        ),
    )
    conv.set_defaults(handler=run)
    conv.add_argument("src", type=existing_folder, metavar="SRC", help="the folder to read")
    conv.add_argument("dst", type=Path, metavar="DST", help="the sequence folder to write")
    conv.add_argument(
        "--format",
        dest="fmt",
        choices=["auto", "humaneva", "anipose", "easymocap", "humantrack"],
        default="auto",
        help="layout of SRC (default: auto, told from the files present)",
    )
    conv.add_argument(
        "--trial", default=None, help="HumanEva: the trial, e.g. Combo_1 (needed if several)"
    )
    conv.add_argument(
        "--cameras",
        type=name_list,
        default=None,
        help="HumanEva: comma-separated cameras to keep, e.g. C1,C2,C3 (default: every camera "
        "with a video of the trial)",
    )
    conv.add_argument(
        "--frames",
        type=frame_range,
        default=None,
        metavar="START:STOP",
        help="HumanEva: frames of the synchronised trial to keep, e.g. 400:600 (default: all)",
    )
    conv.add_argument(
        "--no-truth",
        action="store_true",
        help="HumanEva: do not read the mocap (no ground truth is written)",
    )
    conv.add_argument(
        "--length-unit",
        type=length_unit,
        default="auto",
        metavar="{auto,mm,cm,m}",
        help="peer layouts: unit of the calibration's translations (default: auto, metres when "
        "every camera is within 100 units of the others, as Pose2Sim and EasyMocap write, "
        "else millimetres)",
    )
    conv.add_argument(
        "--images", action="store_true", help="write re-encoded frames as PNG folders (lossless)"
    )
    conv.add_argument("--force", action="store_true", help="replace DST if it exists")


def run(args: argparse.Namespace) -> int:
    """Convert SRC into DST; print what was written and how to check it."""
    from humantrack.io.convert import convert

    options: dict = {"truth": not args.no_truth, "length_unit_mm": args.length_unit}
    if args.trial is not None:
        options["trial"] = args.trial
    if args.cameras is not None:
        options["cameras"] = args.cameras
    if args.frames is not None:
        options["frames"] = args.frames
    seq = convert(args.src, args.dst, args.fmt, images=args.images, force=args.force, **options)
    truth = "with" if seq.ground_truth_joints() is not None else "without"
    print(
        f"{seq.info.name}: {seq.n_frames} frames x {len(seq.cameras)} cameras "
        f"({', '.join(seq.camera_names)}), {truth} ground truth, in {args.dst}"
    )
    print(f"  check it with:  humantrack check {args.dst}")
    return 0
