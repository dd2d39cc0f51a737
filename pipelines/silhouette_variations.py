"""Silhouette scores across named studio variations, nothing tuned on any of them.

For each variation of :mod:`humantrack.render.studio.variations` and each clip, render the
first frames (cached) and score, against the studio's true masks:

- the baseline with its delta tuned from the true shadows (an upper bound) and with the delta
  estimated from the sequence;
- the improved chain with the parameters estimated per camera from the sequence and the floor
  test of shadows (the default), without the floor test (``--without-floor-test``) and with
  the fixed values of the paper's reproduction (``--fixed``);
- for eq. 6, the shadow detection and discrimination rates of Prati et al.

python pipelines/silhouette_variations.py --out out/variations --frames 30 --clips walk
python pipelines/silhouette_variations.py --out out/variations --score-frames 15
python pipelines/silhouette_variations.py --out out/variations --only default rig-3 --fixed
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

from humantrack.jobs.silhouette_scores import evaluate_sequence
from humantrack.render.studio.synth import synthesize_clip
from humantrack.render.studio.variations import variation, variation_names
from humantrack.silhouette.config import SilhouetteConfig

STAGES = ("baseline", "baseline_est", "eq5", "shadow_free", "improved")


def _row(name: str, clip: str, n_cams: int, own, fixed, no_floor=None) -> dict:
    row = {
        "variation": name,
        "clip": clip,
        "frames": own.frames,
        "cameras": n_cams,
        "F": {s: own.stages[s].f_measure for s in STAGES},
        "eta": own.shadows["eq6"].detection_rate,
        "xi": own.shadows["eq6"].discrimination_rate,
        "delta_truth": list(own.log10_delta_baseline),
        "delta_estimated": list(own.log10_delta_estimated),
    }
    if fixed is not None:
        row["F_fixed"] = fixed.stages["improved"].f_measure
        row["eta_fixed"] = fixed.shadows["eq6"].detection_rate
        row["xi_fixed"] = fixed.shadows["eq6"].discrimination_rate
    if no_floor is not None:
        row["F_nofloor"] = no_floor.stages["improved"].f_measure
        row["eta_nofloor"] = no_floor.shadows["eq6"].detection_rate
        row["xi_nofloor"] = no_floor.shadows["eq6"].discrimination_rate
    return row


def _table(rows: list[dict]) -> str:
    fixed = any("F_fixed" in r for r in rows)
    no_floor = any("F_nofloor" in r for r in rows)
    head = "| variation | clip | cams | baseline (true delta) | baseline (estimated delta) | "
    head += "improved | eq. 6 eta / xi |"
    if no_floor:
        head += " improved, no floor test | eq. 6 eta / xi, no floor test |"
    if fixed:
        head += " improved, fixed | eq. 6 eta / xi, fixed |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        cells = [
            r["variation"],
            r["clip"],
            str(r["cameras"]),
            f"{r['F']['baseline']:.3f}",
            f"{r['F']['baseline_est']:.3f}",
            f"{r['F']['improved']:.3f}",
            f"{r['eta']:.3f} / {r['xi']:.3f}",
        ]
        if no_floor:
            cells += [
                f"{r.get('F_nofloor', float('nan')):.3f}",
                f"{r.get('eta_nofloor', float('nan')):.3f} / "
                f"{r.get('xi_nofloor', float('nan')):.3f}",
            ]
        if fixed:
            cells += [
                f"{r.get('F_fixed', float('nan')):.3f}",
                f"{r.get('eta_fixed', float('nan')):.3f} / {r.get('xi_fixed', float('nan')):.3f}",
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="renders and results go here")
    ap.add_argument("--frames", type=int, default=30, help="first frames of each clip")
    ap.add_argument(
        "--score-frames", type=int, default=None, help="score only the first of those frames"
    )
    ap.add_argument("--clips", nargs="+", default=["walk", "jog", "balance"])
    ap.add_argument("--only", nargs="+", default=None, help="variation names (default all)")
    ap.add_argument("--fixed", action="store_true", help="also score the fixed thresholds")
    ap.add_argument(
        "--without-floor-test",
        action="store_true",
        help="also score the improved chain without the floor test of shadows",
    )
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    names = args.only or list(variation_names())
    for name in names:
        variation(name)  # unknown names fail before any rendering
    config = SilhouetteConfig()
    results = args.out / "results.json"
    rows = json.loads(results.read_text()) if results.is_file() else []
    done = {(r["variation"], r["clip"], r["frames"]) for r in rows}
    for name in names:
        v = variation(name)
        cams = v.cameras()
        for clip in args.clips:
            if (name, clip, args.frames) in done:
                continue
            t0 = time.perf_counter()
            folder = synthesize_clip(
                clip,
                args.out / name,
                config=v.studio,
                seed=args.seed,
                cameras=cams,
                max_frames=args.frames,
            )
            t1 = time.perf_counter()
            n = args.score_frames
            own = evaluate_sequence(folder, config, max_frames=n, stages=STAGES)
            fixed = no_floor = None
            if args.fixed:
                fixed = evaluate_sequence(folder, config.fixed(), max_frames=n, stages=STAGES)
            if args.without_floor_test:
                off = replace(config, floor=replace(config.floor, enabled=False))
                no_floor = evaluate_sequence(folder, off, max_frames=n, stages=STAGES)
            t2 = time.perf_counter()
            row = _row(name, clip, len(cams), own, fixed, no_floor)
            rows.append(row)
            # Re-read before writing, so that runs on other variations at the same time keep
            # their rows.
            saved = json.loads(results.read_text()) if results.is_file() else []
            key = (name, clip, row["frames"])
            saved = [r for r in saved if (r["variation"], r["clip"], r["frames"]) != key]
            results.write_text(json.dumps([*saved, row], indent=1))
            print(
                f"{name} {clip}: improved F {own.stages['improved'].f_measure:.3f}, "
                f"eta {own.shadows['eq6'].detection_rate:.3f}, "
                f"xi {own.shadows['eq6'].discrimination_rate:.3f} "
                f"(render {t1 - t0:.0f} s, scoring {t2 - t1:.0f} s)",
                flush=True,
            )
    rows = json.loads(results.read_text()) if results.is_file() else rows
    table = _table([r for r in rows if r["variation"] in names and r["clip"] in args.clips])
    (args.out / "table.md").write_text(table + "\n")
    print(table)


if __name__ == "__main__":
    main()
