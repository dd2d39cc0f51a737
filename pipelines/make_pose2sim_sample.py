"""Write the small Pose2Sim sample of ``data/pose2sim-demo/balancing-720/`` used by the tests.

    python pipelines/make_pose2sim_sample.py POSE2SIM_SESSION [--out data/pose2sim-demo]
        [--every 20] [--working-size 720]

Every ``--every``-th frame of the balancing trial's four videos, reduced to the working size
exactly as ``humantrack track`` reduces them (:func:`humantrack.camera.working_size`, area
averaging), re-encoded with OpenCV's MPEG-4 part 2 writer, and the calibration with its
intrinsics scaled to match (:func:`humantrack.camera.camera_at_size`), laid out as a Pose2Sim
trial: ``calibration/Calib_720.toml`` and ``balancing/videos/camNN.mp4``. The frame rate
written is the trial's divided by ``--every``.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import cv2

from humantrack.camera import write_calibration_toml
from humantrack.io.convert import convert
from humantrack.io.sequence import Sequence


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("session", type=Path)
    p.add_argument("--out", type=Path, default=Path("data/pose2sim-demo"))
    p.add_argument("--every", type=int, default=20)
    p.add_argument("--working-size", type=int, default=720)
    args = p.parse_args()
    root = args.out / f"balancing-{args.working_size}"
    with tempfile.TemporaryDirectory() as tmp:
        convert(args.session / "balancing", Path(tmp) / "seq")
        seq = Sequence(Path(tmp) / "seq", working_size=args.working_size)
        (root / "calibration").mkdir(parents=True, exist_ok=True)
        (root / "videos").mkdir(parents=True, exist_ok=True)
        write_calibration_toml(
            root / "calibration" / f"Calib_{args.working_size}.toml", seq.cameras
        )
        fps = seq.info.fps / args.every
        writers = {
            cam.name: cv2.VideoWriter(
                str(root / "videos" / f"cam{k + 1:02d}.mp4"),
                cv2.VideoWriter_fourcc(*"mp4v"),
                fps,
                cam.size,
            )
            for k, cam in enumerate(seq.cameras)
        }
        kept = []
        for frame in seq.frames():
            if frame.index % args.every:
                continue
            kept.append(frame.index)
            for name, image in frame.images.items():
                writers[name].write(cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        for w in writers.values():
            w.release()
    print(f"frames {kept} of the trial at {fps:g} frames/s into {root}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
