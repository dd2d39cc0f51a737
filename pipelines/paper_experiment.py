"""The paper's experiment on the studio clips: the paper's three methods and method 4 x clips x
seeds.

python pipelines/paper_experiment.py --out out/experiment
python pipelines/paper_experiment.py --clips jog --seeds 2 --frames 60 --out out/quick
python pipelines/paper_experiment.py --workers 2      # on a local Dask cluster of 2 processes
python pipelines/paper_experiment.py --methods 3,4 --frames 40 --out out/quick34
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from humantrack._jit import tune_openmp
from humantrack.jobs.experiment import paper_experiment
from humantrack.pipeline.executor import make_executor
from humantrack.progress import Progress
from humantrack.tracking.apf import APFConfig


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/experiment"), help="output folder")
    parser.add_argument(
        "--clips", default="jog,balance,walk", help="comma-separated clips (default: all three)"
    )
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (default: 5)")
    parser.add_argument("--frames", type=int, default=None, help="first N frames of each clip")
    parser.add_argument("--layers", type=int, default=5, help="APF layers (default: 5)")
    parser.add_argument("--particles", type=int, default=200, help="particles (default: 200)")
    parser.add_argument("--scale", type=int, choices=(1, 2, 4), default=4)
    parser.add_argument(
        "--sigma",
        choices=("subject", "default"),
        default="default",
        help="diffusion: the built-in defaults (from the subject's three clips; default) or "
        "from the subject's clips other than the tracked one ('subject')",
    )
    parser.add_argument(
        "--no-fit-shape", action="store_true", help="keep the stature-ratio radii (no fit)"
    )
    parser.add_argument(
        "--ring-points", type=int, default=None, help="samples per cone end ring (default: 8)"
    )
    parser.add_argument(
        "--methods", default="1,2,3,4", help="comma-separated method numbers (default: all four)"
    )
    parser.add_argument(
        "--studio", type=Path, default=None, help="folder of the rendered studio clips"
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=0,
        help="run the cells on a local Dask cluster of N processes (default 0: serially; needs "
        'pip install "humantrack[cluster]")',
    )
    parser.add_argument(
        "--scheduler", default=None, help="run the cells on the Dask cluster at this address"
    )
    args = parser.parse_args()
    extra = {} if args.ring_points is None else {"ring_points": args.ring_points}
    executor = make_executor(args.workers, args.scheduler)
    t0 = time.perf_counter()
    try:
        result = paper_experiment(
            args.out,
            clips=[c for c in args.clips.split(",") if c],
            seeds=tuple(range(args.seeds)),
            max_frames=args.frames,
            apf=APFConfig(layers=args.layers, particles=args.particles),
            scale=args.scale,
            sigma=args.sigma,
            fit_shape=not args.no_fit_shape,
            executor=executor,
            progress=Progress(unit="cells"),
            methods=tuple(int(m) for m in args.methods.split(",") if m),
            cache_root=args.studio,
            **extra,
        )
    finally:
        executor.close()
    print(result.summary.to_string(index=False))
    print(f"{time.perf_counter() - t0:.1f} s on {executor.name}")
    print(f"outputs in {args.out.resolve()}")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
