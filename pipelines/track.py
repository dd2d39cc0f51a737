"""Track a sequence folder into a run folder (the same job as `humantrack track`).

python pipelines/track.py SEQUENCE_DIR --out out/track/walk
python pipelines/track.py SEQUENCE_DIR --out out/track/walk --config my.toml --seed 1
python pipelines/track.py SEQUENCE_DIR --out out/track/walk --resume
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humantrack._jit import tune_openmp
from humantrack.config import load_config, parse_override
from humantrack.jobs.track import run_track
from humantrack.progress import Progress


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sequence", type=Path, help="sequence folder (docs/sequence-format.md)")
    parser.add_argument("--out", type=Path, required=True, help="output (run) folder")
    parser.add_argument("--config", type=Path, default=None, help="settings TOML")
    parser.add_argument("--set", dest="overrides", action="append", default=[], help="KEY=VALUE")
    parser.add_argument("--seed", type=int, default=None, help="run.seed")
    parser.add_argument("--resume", action="store_true", help="continue from the checkpoint")
    parser.add_argument("--force", action="store_true", help="start again in a used folder")
    args = parser.parse_args()
    overrides = [parse_override(o) for o in args.overrides]
    if args.seed is not None:
        overrides.append({"run": {"seed": args.seed}})
    result = run_track(
        args.sequence,
        args.out,
        load_config(args.config, overrides),
        resume=args.resume,
        force=args.force,
        progress=Progress(),
    )
    print(f"{result.frames} frames in {result.out_dir.resolve()}")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
