"""Ablation of method 4's search: each idea alone, then combined (docs/results.md).

python pipelines/search_ablation.py --variants paper,partitions,refine --frames 40 --seeds 2
python pipelines/search_ablation.py --variants paper,method4 --masks true --out out/ablation_true
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack._jit import tune_openmp
from humantrack.jobs.search_ablation import VARIANTS, search_ablation
from humantrack.tracking.apf import APFConfig


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/ablation"), help="output folder")
    parser.add_argument(
        "--variants", default=",".join(VARIANTS), help=f"comma-separated, of {', '.join(VARIANTS)}"
    )
    parser.add_argument("--clips", default="jog", help="comma-separated clips (default: jog)")
    parser.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 (default: 1)")
    parser.add_argument("--first-seed", type=int, default=0, help="first seed (default: 0)")
    parser.add_argument("--frames", type=int, default=40, help="first N frames (0: all)")
    parser.add_argument("--masks", choices=("improved", "true"), default="improved")
    parser.add_argument("--layers", type=int, default=5, help="APF layers (default: 5)")
    parser.add_argument("--particles", type=int, default=200, help="particles (default: 200)")
    parser.add_argument("--scale", type=int, choices=(1, 2, 4), default=4)
    parser.add_argument(
        "--studio", type=Path, default=None, help="folder of the rendered studio clips"
    )
    args = parser.parse_args()
    table = search_ablation(
        args.out,
        [v for v in args.variants.split(",") if v],
        clips=[c for c in args.clips.split(",") if c],
        seeds=tuple(range(args.first_seed, args.first_seed + args.seeds)),
        max_frames=args.frames or None,
        masks=args.masks,
        apf=APFConfig(layers=args.layers, particles=args.particles),
        scale=args.scale,
        studio_root=args.studio,
    )
    cols = ["clip", "variant", "masks", "seed", "mean_mm", "swap_share", "cost", "truth_cost"]
    print(table[cols + ["s_per_frame"]].to_string(index=False, float_format="%.3f"))
    print(f"outputs in {args.out.resolve()}")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
