"""The ``humantrack`` command line: argument parsing, then one library call per subcommand."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from humantrack import __version__
from humantrack._jit import tune_openmp
from humantrack.errors import HumantrackError
from humantrack.progress import Progress

__all__ = ["main", "build_parser"]


def _clip_list(text: str) -> list[str]:
    from humantrack.datasets import CMU_CLIPS

    clips = [c.strip() for c in text.split(",") if c.strip()]
    unknown = [c for c in clips if c not in CMU_CLIPS]
    if unknown or not clips:
        raise argparse.ArgumentTypeError(
            f"unknown clip(s) {', '.join(unknown) or text!r}; choose from {', '.join(CMU_CLIPS)}"
        )
    return clips


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="humantrack",
        description="Markerless multi-view articulated human motion capture.",
    )
    parser.add_argument("--version", action="version", version=f"humantrack {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser(
        "demo",
        help="run the main job on the bundled data",
        description=(
            "Film the bundled CMU subject-02 clips in the synthetic studio (cached after the "
            "first run), extract baseline and improved silhouettes, track every clip with the "
            "three methods of the paper's experiment (baseline + equal fusion, improved + equal, "
            "improved + view adaptive) from the first frame's true state, print the 3-D errors, "
            "and write one .rrd per clip, error-curve PNGs, errors.csv, summary.csv and a run "
            "folder per clip and method. Default: walk and jog, every frame, 5 layers x 200 "
            "particles, one seed (a few minutes on 2 cores). --quick: 20 jog frames, 3 layers x "
            "60 particles (under a minute)."
        ),
    )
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
        type=_clip_list,
        default=None,
        help="comma-separated clips (default: walk,jog; with --quick: jog)",
    )
    demo.add_argument(
        "--frames", type=int, default=None, help="first N frames of each clip (default: all)"
    )
    demo.add_argument(
        "--seeds", type=int, default=1, help="tracker seeds 0..N-1 per method (default: 1)"
    )
    demo.add_argument(
        "--studio-seed", type=int, default=0, help="seed of the studio's sensor noise (default: 0)"
    )
    demo.add_argument(
        "--cache",
        type=Path,
        default=None,
        help="folder of the rendered studio sequences (default: $HUMANTRACK_CACHE or "
        "~/.cache/humantrack, under studio/s2like-seed<SEED>)",
    )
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
    synth.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder, one sub-folder per clip (default: the cache, "
        "$HUMANTRACK_CACHE or ~/.cache/humantrack, under studio/s2like-seed<SEED>)",
    )
    synth.add_argument(
        "--clips",
        type=_clip_list,
        default=["walk", "jog", "balance"],
        help="comma-separated clips to render (default: walk,jog,balance)",
    )
    synth.add_argument("--seed", type=int, default=0, help="seed of the sensor noise (default: 0)")
    synth.add_argument(
        "--frames", type=int, default=None, help="render only the first N frames of each clip"
    )
    synth.add_argument(
        "--config",
        type=Path,
        default=None,
        help="studio settings TOML (any subset of room, light, person, sensor, plates)",
    )
    synth.add_argument(
        "--calibration",
        type=Path,
        default=None,
        help="film with the cameras of this anipose/Pose2Sim calibration TOML instead of the "
        "default HumanEva-II-like rig (image sizes must be even)",
    )
    synth.add_argument("--force", action="store_true", help="re-render even if cached")
    synth.add_argument(
        "--no-record", action="store_true", help="do not write the studio.rrd recordings"
    )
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
    sil.add_argument("--out", type=Path, default=Path("out/silhouettes"), help="output folder")
    sil.add_argument(
        "--clips",
        type=_clip_list,
        default=["walk", "jog", "balance"],
        help="comma-separated studio clips (default: walk,jog,balance)",
    )
    sil.add_argument("--frames", type=int, default=None, help="first N frames of each clip only")
    sil.add_argument("--seed", type=int, default=0, help="seed of the studio noise (default: 0)")
    sil.add_argument(
        "--cache", type=Path, default=None, help="folder of the studio sequences (default: cache)"
    )
    sil.add_argument(
        "--config",
        type=Path,
        default=None,
        help="silhouette settings TOML: [background], [shadow], [levelset], [cleanup] tables",
    )
    sil.add_argument(
        "--record-frames",
        type=int,
        default=60,
        help="record this many frames of every clip to <clip>.rrd in the output folder, with "
        "every stage per view (default: 60; 0 for none)",
    )
    sil.add_argument(
        "--video",
        type=Path,
        default=None,
        help="run on this video instead ('bundled' for the bundled real clip)",
    )
    _add_track(sub)
    _add_evaluate(sub)
    _add_convert(sub)
    _add_check(sub)
    config = sub.add_parser(
        "config",
        help="print every setting of `track` with its default and description",
        description=(
            "Print the documented default configuration of `humantrack track` as TOML (generated "
            "from the settings' dataclasses, so every setting appears). Save it, keep the keys "
            "you change, and pass it with --config."
        ),
    )
    config.add_argument("--out", type=Path, default=None, help="write to this file instead")
    return parser


def _add_track(sub) -> None:
    from humantrack.config import METHOD_NAMES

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
    track.add_argument("sequence", type=Path, metavar="SEQUENCE_DIR", help="sequence folder")
    track.add_argument(
        "--out", type=Path, default=None, help="output folder (default: out/track/<sequence name>)"
    )
    track.add_argument("--config", type=Path, default=None, help="settings TOML (any subset)")
    track.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one setting, e.g. --set tracker.apf.particles=100 (repeatable)",
    )
    track.add_argument("--seed", type=int, default=None, help="seed (run.seed; default 0)")
    track.add_argument(
        "--frames", type=int, default=None, help="track only the first N frames (run.max_frames)"
    )
    track.add_argument(
        "--method",
        choices=list(METHOD_NAMES),
        default=None,
        help="silhouettes and view fusion (run.silhouettes, tracker.fusion; default "
        "improved+equal)",
    )
    track.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted run in the output folder from its checkpoint (its "
        "config.toml is used unless --config is given); results equal an uninterrupted run",
    )
    track.add_argument(
        "--force", action="store_true", help="start again in a folder holding a previous run"
    )
    track.add_argument(
        "--no-record", action="store_true", help="do not write the recording (output.record)"
    )


def _add_evaluate(sub) -> None:
    ev = sub.add_parser(
        "evaluate",
        help="recompute and print the errors of a run folder",
        description=(
            "Recompute the HumanEva 3-D error (mm) and 2-D error per view (px) of a run folder's "
            "joints.csv against the ground truth of the sequence it tracked (named in its "
            "run.toml), print a summary and rewrite metrics.csv."
        ),
    )
    ev.add_argument("run", type=Path, metavar="RUN_DIR", help="a folder written by `track`")
    ev.add_argument("--no-write", action="store_true", help="print only; keep metrics.csv")


def _frame_range(text: str) -> tuple[int, int | None]:
    start, sep, stop = text.partition(":")
    try:
        lo = int(start) if start else 0
        hi = int(stop) if stop else None
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:STOP, e.g. 0:100, got {text!r}") from None
    if not sep or lo < 0 or (hi is not None and hi <= lo):
        raise argparse.ArgumentTypeError(
            f"expected START:STOP with 0 <= START < STOP, got {text!r}"
        )
    return lo, hi


def _length_unit(text: str) -> float | str:
    units = {"auto": "auto", "mm": 1.0, "cm": 10.0, "m": 1000.0}
    if text not in units:
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(units)}, got {text!r}")
    return units[text]


def _add_convert(sub) -> None:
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
    conv.add_argument("src", type=Path, metavar="SRC", help="the folder to read")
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
        default=None,
        help="HumanEva: comma-separated cameras to keep, e.g. C1,C2,C3 (default: every camera "
        "with a video of the trial)",
    )
    conv.add_argument(
        "--frames",
        type=_frame_range,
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
        type=_length_unit,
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


def _add_check(sub) -> None:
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
    chk.add_argument("sequence", type=Path, metavar="SEQUENCE_DIR", help="sequence folder")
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
        type=int,
        default=5,
        help="frames per camera for the person test when background plates exist (default: 5)",
    )


def _convert(args: argparse.Namespace) -> int:
    from humantrack.io.convert import convert

    options: dict = {"truth": not args.no_truth, "length_unit_mm": args.length_unit}
    if args.trial is not None:
        options["trial"] = args.trial
    if args.cameras is not None:
        options["cameras"] = [c.strip() for c in args.cameras.split(",") if c.strip()]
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


def _check(args: argparse.Namespace) -> int:
    from humantrack.jobs.check import check_sequence, format_report, write_overlays

    if args.foreground_frames < 1:
        raise HumantrackError(
            f"--foreground-frames: expected a positive number, got {args.foreground_frames}"
        )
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


def _track(args: argparse.Namespace) -> int:
    from humantrack.config import METHOD_NAMES, load_config, parse_override
    from humantrack.jobs.track import run_track

    out = args.out if args.out is not None else Path("out/track") / args.sequence.name
    config_path = args.config
    if config_path is None and args.resume and (out / "config.toml").is_file():
        config_path = out / "config.toml"
    overrides = [parse_override(o) for o in args.overrides]
    if args.seed is not None:
        overrides.append({"run": {"seed": args.seed}})
    if args.frames is not None:
        overrides.append({"run": {"max_frames": args.frames}})
    if args.method is not None:
        kind, fusion = METHOD_NAMES[args.method]
        overrides.append({"run": {"silhouettes": kind}, "tracker": {"fusion": fusion}})
    if args.no_record:
        overrides.append({"output": {"record": False}})
    if args.frames is not None and args.frames < 1:
        raise HumantrackError(f"--frames: expected a positive number, got {args.frames}")
    config = load_config(config_path, overrides)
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


def _evaluate(args: argparse.Namespace) -> int:
    from humantrack.jobs.track import evaluate_run

    result = evaluate_run(args.run, write=not args.no_write)
    print(result.summary)
    return 0


def _config(args: argparse.Namespace) -> int:
    from humantrack.config import default_toml
    from humantrack.fileio import atomic_write_text

    text = default_toml()
    if args.out is None:
        print(text, end="")
    else:
        atomic_write_text(args.out, text)
        print(f"defaults written to {args.out}")
    return 0


def _synth(args: argparse.Namespace) -> int:
    from humantrack.camera import read_calibration_toml
    from humantrack.jobs.studio import synthesize_default
    from humantrack.render.studio import StudioConfig

    if args.frames is not None and args.frames < 1:
        raise HumantrackError(f"--frames: expected a positive number, got {args.frames}")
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


def _silhouettes(args: argparse.Namespace) -> int:
    import cv2

    from humantrack.jobs.silhouettes import bundled_video, silhouette_report, silhouettes_of_video
    from humantrack.silhouette.config import SilhouetteConfig

    config = SilhouetteConfig.read(args.config) if args.config else SilhouetteConfig()
    if args.video is not None:
        path = bundled_video() if str(args.video) == "bundled" else args.video
        result = silhouettes_of_video(path, config, max_frames=args.frames)
        folder = args.out / "masks"
        folder.mkdir(parents=True, exist_ok=True)
        for i, mask in enumerate(result.masks):
            cv2.imwrite(str(folder / f"{i:06d}.png"), mask.astype("uint8") * 255)
        cover = result.masks.mean(axis=(1, 2))
        source = result.background.model.source
        print(f"{path}: {len(result.masks)} frames, background from the {source}")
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


def _demo(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from humantrack.jobs.demo import DEFAULT, QUICK, run_demo, summary_table
    from humantrack.progress import run_logging

    for name in ("frames", "seeds"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise HumantrackError(f"--{name}: expected a positive number, got {value}")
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
        f"{len(settings.seeds)} seed(s), 3 methods"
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


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``humantrack`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    tune_openmp()
    try:
        commands = {
            "demo": _demo,
            "synth": _synth,
            "silhouettes": _silhouettes,
            "track": _track,
            "evaluate": _evaluate,
            "config": _config,
            "convert": _convert,
            "check": _check,
        }
        return commands[args.command](args)
    except HumantrackError as exc:
        print(f"humantrack {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"humantrack {args.command}: interrupted", file=sys.stderr)
        return 130
