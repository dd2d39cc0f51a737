"""Methods 3 and 4 across the named studio variations, nothing tuned on any of them.

    python pipelines/variation_tracking.py --out out/variation-tracking
    python pipelines/variation_tracking.py --out out/vt --only default rig-3 --frames 20

Renders the first ``--frames`` frames of the clip in every variation (cached in ``--out``),
tracks them with method 3 and method 4 from the first true state
(:mod:`humantrack.jobs.variation_tracking`), and prints per variation the mean 3-D error, its
ratio to the default studio's and the share of frames with a limb on the wrong side. An
interrupted run resumes from ``variation_tracking.csv``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack._jit import tune_openmp
from humantrack.jobs.variation_tracking import METHODS, ratio_table, track_variations
from humantrack.render.studio.variations import variation_names
from humantrack.tracking.apf import APFConfig


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="renders and results go here")
    ap.add_argument("--clip", default="walk", help="bundled clip (default: walk)")
    ap.add_argument("--frames", type=int, default=40, help="first frames (default: 40)")
    ap.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 (default: 1)")
    ap.add_argument("--only", nargs="+", default=None, help="variation names (default: all)")
    ap.add_argument("--methods", default=",".join(METHODS), help="comma-separated")
    ap.add_argument("--layers", type=int, default=5)
    ap.add_argument("--particles", type=int, default=200)
    args = ap.parse_args()
    tune_openmp()
    names = args.only or list(variation_names())
    if "default" not in names:
        names = ["default", *names]
    rows = track_variations(
        args.out,
        names,
        clip=args.clip,
        frames=args.frames,
        seeds=range(args.seeds),
        methods=[m for m in args.methods.split(",") if m],
        apf=APFConfig(layers=args.layers, particles=args.particles),
    )
    table = ratio_table(rows[(rows["clip"] == args.clip) & (rows["frames"] == args.frames)])
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
