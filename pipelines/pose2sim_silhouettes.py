"""Figure: the improved chain's silhouettes on a real capture without background plates.

Reads the four videos of a Pose2Sim trial folder (``<folder>/balancing/videos/cam*.mp4`` in the
Pose2Sim demo session; any folder with a ``videos/`` sub-folder of that trial works), reduces the
frames by ``--scale`` (``cv2.INTER_AREA``; the silhouette chain needs no calibration, so no
intrinsics are involved), estimates each camera's background from its own frames with the
plate-free masked median (:mod:`humantrack.silhouette.plate_free`) and runs the improved chain
on the chosen frames. The figure has one row per camera and, per frame, the frame beside its
silhouette: white the silhouette, red the pixels whose background is unknown (never uncovered
by the person in the frames used). Prints, per camera, what the background estimate did.

    python pipelines/pose2sim_silhouettes.py /path/to/pose2sim-demo --other-trials static \\
        --out docs/images/pose2sim-silhouettes.png

With ``--other-trials``, each camera's background combines the plate-free backgrounds of the
trial and of the other trials (:mod:`humantrack.silhouette.other_trials`).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from humantrack._jit import tune_openmp
from humantrack.jobs.silhouettes import read_video
from humantrack.pipeline.trial_backgrounds import fit_to_size
from humantrack.progress import Progress
from humantrack.silhouette.chain import improved_silhouette
from humantrack.silhouette.config import SilhouetteConfig
from humantrack.silhouette.other_trials import TrialFrames, combine_trials
from humantrack.silhouette.plate_free import background_without_plates, sample_indices

#: Colour (RGB) of the unknown pixels in the mask panels.
UNKNOWN_RGB = (220, 40, 40)


def videos_of(folder: Path, trial: str) -> list[Path]:
    """The trial's videos in sorted order (as Pose2Sim pairs them with its cameras)."""
    for where in (folder / trial / "videos", folder / "videos"):
        found = sorted(p for p in where.glob("*") if p.suffix.lower() in (".mp4", ".avi", ".mov"))
        if found:
            return found
    raise SystemExit(f"{folder}: no videos in {trial}/videos/ or videos/")


def reduced(frames: list[np.ndarray], scale: float) -> np.ndarray:
    """(T, h, w, 3) uint8: every frame resized by ``scale`` with area averaging."""
    h, w = frames[0].shape[:2]
    size = (max(int(round(w * scale)), 1), max(int(round(h * scale)), 1))
    return np.stack([cv2.resize(f, size, interpolation=cv2.INTER_AREA) for f in frames])


def panel(frame: np.ndarray, mask: np.ndarray, unknown: np.ndarray) -> np.ndarray:
    """The frame beside its silhouette (white) with the unknown pixels (red)."""
    right = np.zeros_like(frame)
    right[mask] = 255
    right[unknown] = UNKNOWN_RGB
    gap = np.full((frame.shape[0], 4, 3), 255, np.uint8)
    return np.concatenate([frame, gap, right], axis=1)


def label(image: np.ndarray, text: str) -> np.ndarray:
    out = image.copy()
    cv2.putText(out, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 0), 1, cv2.LINE_AA)
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="Pose2Sim session or trial folder")
    parser.add_argument("--trial", default="balancing", help="trial sub-folder (default balancing)")
    parser.add_argument("--frames", default="0,50,99", help="frames shown (default 0,50,99)")
    parser.add_argument("--scale", type=float, default=0.25, help="frame reduction (default 1/4)")
    parser.add_argument(
        "--display-scale", type=float, default=0.75, help="figure reduction (default 0.75)"
    )
    parser.add_argument("--out", type=Path, default=Path("docs/images/pose2sim-silhouettes.png"))
    parser.add_argument(
        "--other-trials",
        default="",
        help="comma-separated trials of the same session whose frames help the background "
        "(silhouette.background.other_trials), e.g. static",
    )
    args = parser.parse_args()
    others = [t for t in args.other_trials.split(",") if t]
    shown = [int(f) for f in args.frames.split(",") if f]
    config = SilhouetteConfig()
    progress = Progress()
    rows = []
    other_videos = [videos_of(args.folder, t) for t in others]
    for cam, path in enumerate(videos_of(args.folder, args.trial)):
        t0 = time.perf_counter()
        frames = reduced(list(read_video(path)), args.scale)
        if max(shown) >= len(frames):
            raise SystemExit(f"{path}: {len(frames)} frames, cannot show frame {max(shown)}")
        trials = []
        for k, video in enumerate([path] + [v[cam] for v in other_videos]):
            stack = frames if k == 0 else reduced(list(read_video(video)), args.scale)
            stack, padded = fit_to_size(stack, (frames.shape[2], frames.shape[1]))
            indices = sample_indices(len(stack), config.background)
            own = background_without_plates(
                stack[indices], config, progress=progress, label=f"background {video}"
            )
            own = dataclasses.replace(own, unknown=own.unknown | padded)
            trials.append(TrialFrames(own, stack[indices], video.parent.parent.name))
        estimate = combine_trials(trials)
        view = estimate.view()
        tiles = []
        for t in shown:
            mask = improved_silhouette(frames[t], view, config).silhouette
            tiles.append(label(panel(frames[t], mask, estimate.unknown), f"{path.stem} frame {t}"))
            tiles.append(np.full((frames.shape[1], 10, 3), 255, np.uint8))
        rows.append(np.concatenate(tiles[:-1], axis=1))
        rows.append(np.full((6, rows[-1].shape[1], 3), 255, np.uint8))
        h, w = frames.shape[1:3]
        print(
            f"{path.name}: {len(frames)} frames at {w} x {h}; {estimate.summary()}; "
            f"{time.perf_counter() - t0:.0f} s",
            flush=True,
        )
    # Cameras decode at slightly different widths (1080 or 1088 columns): pad the rows.
    width = max(row.shape[1] for row in rows)
    rows = [np.pad(r, ((0, 0), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows]
    figure = np.concatenate(rows[:-1], axis=0)
    if args.display_scale != 1.0:
        h, w = figure.shape[:2]
        size = (int(round(w * args.display_scale)), int(round(h * args.display_scale)))
        figure = cv2.resize(figure, size, interpolation=cv2.INTER_AREA)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # A 128-colour palette keeps the PNG small (the masks are three colours anyway).
    Image.fromarray(figure).quantize(colors=128, dither=Image.Dither.NONE).save(
        args.out, optimize=True
    )
    print(f"wrote {args.out} ({args.out.stat().st_size / 1024:.0f} KB)")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
