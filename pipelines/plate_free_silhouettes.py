"""Score the silhouette chains on the studio clips with and without their background plates.

For every clip and background (``plates``: the clip's ``background/`` plates; ``masked
median`` and ``temporal median``: the plates ignored, the background estimated from the frames
as ``BackgroundConfig.without_plates`` says) this runs
:func:`humantrack.jobs.silhouette_scores.evaluate_sequence` and writes one row per clip and
background: pooled precision, recall and F of the baseline and improved chains against the true
person masks, the share of the image whose background is unknown and the share of the true
person's pixels there (means over the cameras), and the seconds taken. Writes
``plate_free.csv`` and ``plate_free.md`` to ``--out`` and prints the Markdown table.

Every parameter of the plate-free background comes from the sequence itself or from the
defaults of :class:`~humantrack.silhouette.config.BackgroundConfig`; nothing here is set per
clip. The backgrounds always use the whole clip; ``--frames`` and ``--frame-step`` only choose
the frames scored.

    python pipelines/plate_free_silhouettes.py --out out/plate-free
    python pipelines/plate_free_silhouettes.py --clips balance --frames 40 --out out/pf-quick
    python pipelines/plate_free_silhouettes.py --other-clips --frame-step 6 --no-baseline \
        --backgrounds "masked median" --out out/plate-free-trials

``--other-clips`` treats the clips as one session: each clip's plate-free background also
uses the other clips (:mod:`humantrack.silhouette.other_trials`).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import time
from pathlib import Path

from humantrack._jit import tune_openmp
from humantrack.jobs.silhouette_scores import evaluate_sequence
from humantrack.jobs.studio import synthesize_default
from humantrack.progress import Progress
from humantrack.silhouette.config import SilhouetteConfig

BACKGROUNDS = ("plates", "masked median", "temporal median")
COLUMNS = (
    "clip",
    "frames",
    "background",
    "normalise_exposure",
    "improved_f",
    "improved_precision",
    "improved_recall",
    "baseline_f",
    "unknown_image_share",
    "unknown_person_share",
    "seconds",
)


def measure(
    folder: Path,
    background: str,
    config: SilhouetteConfig,
    frames: int | None,
    progress,
    frame_step: int = 1,
    stages: tuple[str, ...] = ("baseline", "improved"),
) -> dict[str, object]:
    """One row: ``background`` is one of :data:`BACKGROUNDS`."""
    plates = background == "plates"
    if not plates:
        bc = dataclasses.replace(config.background, without_plates=background)
        config = dataclasses.replace(config, background=bc)
    t0 = time.perf_counter()
    lines: list[str] = []
    r = evaluate_sequence(
        folder,
        config,
        max_frames=frames,
        stages=stages,
        progress=progress,
        plates=plates,
        log=lines.append,
        frame_step=frame_step,
    )
    for line in lines:
        print(f"  {r.name}: {line}")
    imp = r.stages["improved"]
    base = r.stages.get("baseline")
    n_cams = max(len(r.unknown), 1)
    return {
        "clip": r.name,
        "frames": r.frames,
        "background": background,
        "normalise_exposure": config.background.normalise_exposure,
        "improved_f": f"{imp.f_measure:.4f}",
        "improved_precision": f"{imp.precision:.4f}",
        "improved_recall": f"{imp.recall:.4f}",
        "baseline_f": "" if base is None else f"{base.f_measure:.4f}",
        "unknown_image_share": f"{sum(u[0] for u in r.unknown.values()) / n_cams:.5f}",
        "unknown_person_share": f"{sum(u[1] for u in r.unknown.values()) / n_cams:.5f}",
        "seconds": f"{time.perf_counter() - t0:.0f}",
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/plate-free"))
    parser.add_argument("--clips", default="walk,jog,balance", help="comma-separated clips")
    parser.add_argument("--frames", type=int, default=None, help="first N frames of each clip")
    parser.add_argument(
        "--frame-step", type=int, default=1, help="score every N-th frame (default: every frame)"
    )
    parser.add_argument(
        "--backgrounds",
        default=",".join(BACKGROUNDS),
        help=f"comma-separated, of {', '.join(BACKGROUNDS)} (default: all)",
    )
    parser.add_argument(
        "--no-baseline", action="store_true", help="score the improved chain only (faster)"
    )
    parser.add_argument(
        "--other-clips",
        action="store_true",
        help="without plates, give each clip the other clips of --clips as "
        "silhouette.background.other_trials (one session of trials)",
    )
    parser.add_argument("--cache", type=Path, default=None, help="folder of the studio clips")
    parser.add_argument("--config", type=Path, default=None, help="silhouette settings TOML")
    args = parser.parse_args()
    config = SilhouetteConfig.read(args.config) if args.config else SilhouetteConfig()
    clips = [c for c in args.clips.split(",") if c]
    kinds = [b for b in args.backgrounds.split(",") if b]
    unknown = [b for b in kinds if b not in BACKGROUNDS]
    if unknown:
        parser.error(f"--backgrounds: expected some of {', '.join(BACKGROUNDS)}, got {unknown}")
    progress = Progress()
    folders = synthesize_default(args.cache, clips=clips, record=False, progress=progress)
    rows = []
    for folder in folders:
        own = config
        if args.other_clips:
            others = tuple(str(f) for f in folders if f != folder)
            bg = dataclasses.replace(config.background, other_trials=others)
            own = dataclasses.replace(config, background=bg)
        for kind in kinds:
            stages = ("improved",) if args.no_baseline else ("baseline", "improved")
            rows.append(measure(folder, kind, own, args.frames, progress, args.frame_step, stages))
            print(" ".join(f"{k}={v}" for k, v in rows[-1].items()), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "plate_free.csv").open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(str(r[k]) for k in COLUMNS) + " |" for r in rows]
    (args.out / "plate_free.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    print(f"wrote {args.out / 'plate_free.csv'} and plate_free.md")
    return 0


if __name__ == "__main__":
    tune_openmp()
    raise SystemExit(main())
