"""How much of each camera's foreground the cross-view agreement removes, on a run's frames.

    python pipelines/agreement_shares.py RUN_DIR [--frames 0,30,50,70,99]
        [--min-cover 0.0,0.3]

``RUN_DIR`` is a ``humantrack track`` run folder (for example the ``run/`` folder that
``pipelines/benchmark_pose2sim.py`` writes). Its ``config.toml`` and ``run.toml`` give the
sequence, the working size and the silhouette settings. The script computes the sequence's
backgrounds as the run did, runs the run's silhouette chain on the chosen frames, and prints,
per ``region.agreement.min_cover`` and camera, the mean share of the foreground that
:func:`humantrack.pipeline.region_stage.agree_on_frame` removes (the grid at the rays' meeting
point, as on a frame without a confirmed estimate), with the agreement switched on.
"""

from __future__ import annotations

import argparse
import dataclasses
import tomllib
from pathlib import Path

import numpy as np

from humantrack.config import load_config
from humantrack.io.sequence import Sequence
from humantrack.pipeline.region_stage import agree_on_frame
from humantrack.pipeline.stages import SilhouetteStage, sequence_backgrounds, sequence_packets
from humantrack.silhouette.calibrate import calibrate_sequence


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path, help="a humantrack track run folder")
    p.add_argument("--frames", default="0,30,50,70,99")
    p.add_argument("--min-cover", default="0.0,0.3", help="comma-separated min_cover values")
    args = p.parse_args()
    config = load_config(args.run / "config.toml")
    info = tomllib.loads((args.run / "run.toml").read_text())
    seq = Sequence(info["sequence"], working_size=config.run.working_size)
    frames = sorted(int(f) for f in args.frames.split(","))
    kind = config.run.silhouettes
    backgrounds = sequence_backgrounds(seq, config.silhouette, log=print)
    backgrounds = calibrate_sequence(seq, backgrounds, config.silhouette)
    stage = SilhouetteStage(
        backgrounds, config.silhouette, list(seq.camera_names), None, (kind,), seq.cameras
    )
    shown = []
    for packet in sequence_packets(seq, frames[0], frames[-1] + 1, truth=False):
        if packet.index in frames:
            stage.process(packet)
            sils = packet.data["silhouettes"]
            masks = [sils[c][kind] for c in seq.camera_names]
            shown.append((masks, [sils[c].get("unknown") for c in seq.camera_names]))
    print(f"frames {frames}, {kind} silhouettes at the working size")
    for cover in (float(v) for v in args.min_cover.split(",")):
        agreement = dataclasses.replace(config.region.agreement, enabled=True, min_cover=cover)
        shares = []
        for masks, unknown in shown:
            _, removed = agree_on_frame(masks, seq.cameras, agreement, unknown)
            shares.append(
                [
                    removed.get(c, 0) / max(int(m.sum()), 1)
                    for c, m in zip(seq.camera_names, masks, strict=True)
                ]
            )
        mean = np.mean(shares, axis=0)
        cams = ", ".join(
            f"{c} {100 * v:.1f} %" for c, v in zip(seq.camera_names, mean, strict=True)
        )
        print(f"min_cover {cover:.2f}: foreground removed {cams}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
