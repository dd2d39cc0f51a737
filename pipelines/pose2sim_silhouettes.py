"""Figure: the silhouettes ``humantrack track`` works with on a real capture without plates.

    python pipelines/pose2sim_silhouettes.py /path/to/pose2sim-demo --other-trials static \\
        [--frames 0,50,99] [--work out/pose2sim-silhouettes] [--set KEY=VALUE ...] \\
        [--out docs/images/pose2sim-silhouettes.png]

Converts the trial of a Pose2Sim session (``humantrack convert``, into ``--work``), reads it at
the track job's working size (``run.working_size``) and builds the silhouettes exactly as the
track job's silhouette stage does: the plate-free background of each camera (with the other
trials' help given by ``--other-trials``, ``silhouette.background.other_trials``), the
sequence's own shadow and level-set parameters, and the floor test of shadows across the
calibrated views. The figure has one row per camera and, per frame shown, the frame beside its
silhouette: white the silhouette, red the pixels whose background is unknown (never uncovered
by the person). Prints each camera's share of foreground per frame shown.

Pose2Sim: Pagnon, Domalain and Reveret, "Pose2Sim: An open-source Python package for
multiview markerless kinematics", Journal of Open Source Software, 2022.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from humantrack._jit import tune_openmp
from humantrack.config import load_config, parse_override
from humantrack.io.convert import convert
from humantrack.jobs.track import open_track_inputs
from humantrack.pipeline.runner import FramePacket
from humantrack.pipeline.stages import SilhouetteStage, calibrated_backgrounds

#: Colour (RGB) of the unknown pixels in the mask panels.
UNKNOWN_RGB = (220, 40, 40)


def panel(frame: np.ndarray, mask: np.ndarray, unknown: np.ndarray | None) -> np.ndarray:
    """The frame beside its silhouette (white) with the unknown pixels (red)."""
    right = np.zeros_like(frame)
    right[mask] = 255
    if unknown is not None:
        right[unknown] = UNKNOWN_RGB
    gap = np.full((frame.shape[0], 4, 3), 255, np.uint8)
    return np.concatenate([frame, gap, right], axis=1)


def label(image: np.ndarray, text: str) -> np.ndarray:
    out = image.copy()
    cv2.putText(out, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 0), 1, cv2.LINE_AA)
    return out


def _args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("session", type=Path, help="the Pose2Sim session folder")
    p.add_argument("--trial", default="balancing", help="trial sub-folder (default balancing)")
    p.add_argument("--frames", default="0,50,99", help="frames shown (default 0,50,99)")
    p.add_argument(
        "--other-trials",
        default="",
        help="comma-separated trials of the same session whose frames help the background "
        "(silhouette.background.other_trials), e.g. static",
    )
    p.add_argument("--work", type=Path, default=Path("out/pose2sim-silhouettes"))
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument(
        "--display-scale", type=float, default=0.5, help="figure reduction (default 0.5)"
    )
    p.add_argument("--out", type=Path, default=Path("docs/images/pose2sim-silhouettes.png"))
    return p.parse_args()


def main() -> int:
    args = _args()
    shown = [int(f) for f in args.frames.split(",") if f]
    others = [t for t in args.other_trials.split(",") if t]
    overrides = []
    if others:
        listed = ", ".join(f'"../{t}"' for t in others)
        overrides.append(parse_override(f"silhouette.background.other_trials=[{listed}]"))
    config = load_config(None, overrides + [parse_override(s) for s in args.set])
    t0 = time.perf_counter()
    convert(args.session / args.trial, args.work / "sequence", force=True)
    for other in others:
        convert(args.session / other, args.work / other, force=True)
    seq = open_track_inputs(args.work / "sequence", config).sequence
    if max(shown) >= seq.n_frames:
        raise SystemExit(f"{args.trial}: {seq.n_frames} frames, cannot show frame {max(shown)}")
    names = list(seq.camera_names)
    backgrounds = calibrated_backgrounds(seq, config.silhouette, log=print)
    stage = SilhouetteStage(backgrounds, config.silhouette, names, None, ("improved",), seq.cameras)
    tiles: dict[str, list[np.ndarray]] = {c: [] for c in names}
    for t in shown:
        frame = next(iter(seq.frames(t, t + 1)))
        packet = FramePacket(t, dict(frame.images))
        stage.process(packet)
        for cam in names:
            mask = packet.data["silhouettes"][cam]["improved"]
            image = frame.images[cam]
            tile = panel(image, mask, backgrounds[cam].unknown)
            tiles[cam].append(label(tile, f"{cam} frame {t}"))
            print(f"{cam} frame {t}: foreground {100 * mask.mean():.1f} % of the image")
    rows = []
    for cam in names:
        gap = np.full((tiles[cam][0].shape[0], 10, 3), 255, np.uint8)
        row = [x for tile in tiles[cam] for x in (tile, gap)][:-1]
        rows.append(np.concatenate(row, axis=1))
    # Cameras may decode at slightly different sizes (1080 or 1088 columns): pad the rows.
    width = max(r.shape[1] for r in rows)
    rows = [np.pad(r, ((0, 6), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in rows]
    figure = np.concatenate(rows, axis=0)[:-6]
    if args.display_scale != 1.0:
        h, w = figure.shape[:2]
        size = (int(round(w * args.display_scale)), int(round(h * args.display_scale)))
        figure = cv2.resize(figure, size, interpolation=cv2.INTER_AREA)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # A 128-colour palette keeps the PNG small (the masks are three colours anyway).
    Image.fromarray(figure).quantize(colors=128, dither=Image.Dither.NONE).save(
        args.out, optimize=True
    )
    print(f"wrote {args.out} ({args.out.stat().st_size / 1024:.0f} KB) in "
          f"{time.perf_counter() - t0:.0f} s")  # fmt: skip
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
