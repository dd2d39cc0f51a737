"""The cases of ``pipelines/bad_inputs.py``: each damages a copy of a small sequence (or of a
finished run of it) and names the command to run and what a right outcome is.

Items refer to the numbered defects of docs/bad-inputs.md; ``new`` marks further faults.
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

QUICK = [
    "--frames",
    "2",
    "--set",
    "tracker.apf.particles=20",
    "--set",
    "tracker.apf.layers=1",
    "--set",
    "tracker.fit_shape=false",
    "--no-record",
]


@dataclass
class Ctx:
    """One case's folders: ``seq`` (a private copy), ``run`` (a finished run of ``seq``, or
    None), ``tmp`` (an empty folder for anything else)."""

    seq: Path
    run: Path | None
    tmp: Path


@dataclass(frozen=True)
class Case:
    """``setup(ctx)`` damages the copies and returns the command's arguments; ``verify(ctx,
    done)`` returns ``"<category>: why"`` when the outcome is wrong in a way the exit status does
    not show (None when it is right)."""

    name: str
    item: str
    expect: str  # "refuse" or "ok"
    setup: Callable[[Ctx], list[str]]
    verify: Callable[[Ctx, subprocess.CompletedProcess], str | None] | None = None
    needs_run: bool = False


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` by relative path, with its bytes."""
    if not folder.is_dir():
        return {}
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


# --- damaging helpers -------------------------------------------------------------------


def edit_truth(ctx: Ctx, edit: Callable[[pd.DataFrame], pd.DataFrame]) -> None:
    path = ctx.seq / "groundtruth" / "joints.csv"
    edit(pd.read_csv(path)).to_csv(path, index=False)


def metres(ctx: Ctx) -> None:
    path = ctx.seq / "calibration.toml"
    lines = []
    for line in path.read_text().splitlines():
        if line.startswith("translation = "):
            values = [float(v) / 1000 for v in line.split("[")[1].rstrip("]").split(",")]
            line = "translation = [" + ", ".join(repr(v) for v in values) + "]"
        lines.append(line)
    path.write_text("\n".join(lines) + "\n")


def edit_checkpoint(ctx: Ctx, edit: Callable[[dict], None]) -> None:
    path = ctx.run / "checkpoint.npz"
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays.pop("meta")))
    edit(meta)
    buffer = io.BytesIO()
    np.savez(buffer, meta=np.array(json.dumps(meta)), **arrays)
    path.write_bytes(buffer.getvalue())


def damage_video(path: Path) -> None:
    with open(path, "r+b") as fh:
        fh.seek(30000)
        fh.write(bytes(40000))


def write_video(path: Path, size: tuple[int, int], n: int) -> None:
    import cv2

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 60.0, size)
    for _ in range(n):
        writer.write(np.full((size[1], size[0], 3), 90, np.uint8))
    writer.release()


def track(ctx: Ctx, out: Path | None = None, *extra: str) -> list[str]:
    out = ctx.tmp / "out" if out is None else out
    return ["track", str(ctx.seq), "--out", str(out), *QUICK, *extra]


def on_run(ctx: Ctx, *extra: str) -> list[str]:
    return ["track", str(ctx.seq), "--out", str(ctx.run), *QUICK, *extra]


# --- verifications ----------------------------------------------------------------------


def no_tracking(ctx: Ctx, done) -> str | None:
    if (ctx.tmp / "out" / "joints.csv").exists() and done.returncode != 0:
        return "misleading: refused after the tables were started"
    return None


def run_untouched(before: dict[str, bytes]):
    def verify(ctx: Ctx, done) -> str | None:
        after = snapshot(ctx.run)
        changed = [k for k in before if before[k] != after.get(k)]
        return f"data loss: changed {', '.join(sorted(changed)[:4])}" if changed else None

    return verify


def swapped_rows_match(ctx: Ctx, done) -> str | None:
    env = {**os.environ, "PYTHONPATH": os.environ.get("BAD_INPUTS_CODE", "")}
    out = ctx.tmp / "out"
    if done.returncode != 0:
        return None
    metrics = (out / "metrics.csv").read_bytes()
    again = subprocess.run(
        [sys.executable, "-m", "humantrack", "evaluate", str(out)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ctx.tmp,
    )
    if again.returncode != 0:
        return "silent wrong: evaluate refuses what track accepted"
    if (out / "metrics.csv").read_bytes() != metrics:
        return "silent wrong: track's errors differ from evaluate's for the same run"
    return None


def previous_run_wording(ctx: Ctx, done) -> str | None:
    if "previous run" in done.stderr:
        return "misleading: ground truth called a previous run"
    return None


def force_clean(ctx: Ctx, done) -> str | None:
    out = ctx.run
    if done.returncode != 0:
        return None
    if (out / "shape.toml").exists():
        return "silent wrong: a stale shape.toml of the previous run is kept"
    if not (out / "notes.txt").is_file():
        return "data loss: a file the run does not write was removed"
    if len(pd.read_csv(out / "metrics.csv")) != 1:
        return "silent wrong: metrics.csv does not hold the new run's frame"
    return None


def convert_kept_all(ctx: Ctx, done) -> str | None:
    if done.returncode != 0:
        return None
    lost = sorted(set(snapshot(ctx.seq)) - set(snapshot(ctx.tmp / "copy")))
    return f"data loss: the copy lacks {len(lost)} files, e.g. {lost[0]}" if lost else None


def seq_untouched(before_of: Callable[[Ctx], dict[str, bytes]]):
    def verify(ctx: Ctx, done) -> str | None:
        if snapshot(ctx.seq) != before_of(ctx):
            return "data loss: files of the sequence were changed or removed"
        return None

    return verify


def std_matches(ctx: Ctx, done) -> str | None:
    import re

    log = (ctx.run / "track.log").read_text()
    logged = re.search(r"std ([0-9.]+)\)", log)
    printed = re.search(r"std ([0-9.]+) mm", done.stdout)
    if logged and printed and logged.group(1) != printed.group(1):
        return f"misleading: track says std {logged.group(1)}, evaluate {printed.group(1)}"
    return None


def resume_extends(ctx: Ctx, done) -> str | None:
    import tomllib

    if done.returncode != 0:
        return None
    info = tomllib.loads((ctx.run / "run.toml").read_text())
    rows = len(pd.read_csv(ctx.run / "joints.csv"))
    if not (info["frames"] == info["frames_done"] == rows == 3):
        return f"silent wrong: run.toml frames {info['frames']}, tables {rows} rows"
    return None


def no_partial(ctx: Ctx, done) -> str | None:
    if (ctx.tmp / "file.partial").exists():
        return "data loss: FILE.partial left behind"
    return None


def masks_fresh(ctx: Ctx, done) -> str | None:
    if (ctx.tmp / "sil" / "masks" / "000099.png").exists():
        return "silent wrong: a stale mask of an earlier run is kept"
    return None


# --- the cases --------------------------------------------------------------------------

_SNAP: dict[str, dict[str, bytes]] = {}


def _keep(ctx: Ctx, key: str) -> None:
    _SNAP[key] = snapshot(ctx.seq)


def case_out_in_truth(ctx: Ctx, force: bool) -> list[str]:
    _keep(ctx, "seq")
    return track(ctx, ctx.seq / "groundtruth", *(["--force"] if force else []))


def case_resume_fewer(ctx: Ctx) -> list[str]:
    _SNAP["run"] = snapshot(ctx.run)
    return on_run(ctx, "--resume", "--frames", "1")


def case_checkpoint(edit: Callable[[dict], None]):
    def setup(ctx: Ctx) -> list[str]:
        edit_checkpoint(ctx, edit)
        _SNAP["run"] = snapshot(ctx.run)
        return on_run(ctx, "--resume")

    return setup


def _truncate_checkpoint(ctx: Ctx) -> list[str]:
    path = ctx.run / "checkpoint.npz"
    path.write_bytes(path.read_bytes()[:200])
    _SNAP["run"] = snapshot(ctx.run)
    return on_run(ctx, "--resume")


def _stale_force(ctx: Ctx) -> list[str]:
    (ctx.run / "shape.toml").write_text("stale = true\n")
    (ctx.run / "notes.txt").write_text("mine\n")
    return on_run(ctx, "--force", "--frames", "1")


def _both_sources(ctx: Ctx) -> list[str]:
    (ctx.seq / "images" / "C2").mkdir(parents=True)
    shutil.copy(ctx.seq / "groundtruth" / "masks" / "C2" / "000000.png", ctx.seq / "images" / "C2")
    return ["check", str(ctx.seq)]


def _plates_size(ctx: Ctx) -> list[str]:
    write_video(ctx.seq / "background" / "C1.avi", (320, 240), 3)
    return ["check", str(ctx.seq)]


def _garbage(rel: str, command: str = "track"):
    def setup(ctx: Ctx) -> list[str]:
        (ctx.seq / rel).write_bytes(b"\xff\xfe\x00 not text")
        return track(ctx) if command == "track" else ["check", str(ctx.seq)]

    return setup


def _run_toml(text: str):
    def setup(ctx: Ctx) -> list[str]:
        (ctx.tmp / "r").mkdir()
        (ctx.tmp / "r" / "run.toml").write_text(text)
        return ["evaluate", str(ctx.tmp / "r")]

    return setup


def _set(*pairs: str):
    def setup(ctx: Ctx) -> list[str]:
        extra = [x for p in pairs for x in ("--set", p)]
        return track(ctx, None, *extra)

    return setup


def _file_out(ctx: Ctx) -> list[str]:
    (ctx.tmp / "out").write_text("a file\n")
    return track(ctx)


def _under_file(ctx: Ctx) -> list[str]:
    (ctx.tmp / "f").write_text("a file\n")
    return track(ctx, ctx.tmp / "f" / "out")


def _convert_file(ctx: Ctx) -> list[str]:
    (ctx.tmp / "file").write_text("a file\n")
    return ["convert", str(ctx.seq), str(ctx.tmp / "file"), "--force"]


def _killed_early(ctx: Ctx) -> list[str]:
    (ctx.run / "checkpoint.npz").unlink()
    return on_run(ctx, "--resume")


def _killed_early_verify(ctx: Ctx, done) -> str | None:
    if "--force" not in done.stderr:
        return "misleading: the refusal does not name --force"
    return None


def _stale_masks(ctx: Ctx) -> list[str]:
    (ctx.tmp / "sil" / "masks").mkdir(parents=True)
    (ctx.tmp / "sil" / "masks" / "000099.png").write_bytes(b"stale")
    video = ctx.seq / "video" / "C1.avi"
    return ["silhouettes", "--video", str(video), "--out", str(ctx.tmp / "sil"), "--frames", "2"]


def _delta_cycle(ctx: Ctx) -> list[str]:
    return track(
        ctx,
        None,
        "--method",
        "baseline+equal",
        "--set",
        "silhouette.background.log10_delta_baseline=[80.0, 60.0]",
    )


def _ffmpeg_quiet(ctx: Ctx, done) -> str | None:
    return "misleading: FFmpeg's decoder lines on stderr" if "overread" in done.stderr else None


def _shift(t: pd.DataFrame) -> pd.DataFrame:
    t["frame"] += 1
    return t


def _dup(t: pd.DataFrame) -> pd.DataFrame:
    t.loc[1, "frame"] = 0
    return t


def _truth(edit: Callable[[pd.DataFrame], pd.DataFrame]):
    def setup(ctx: Ctx) -> list[str]:
        edit_truth(ctx, edit)
        return track(ctx)

    return setup


def _do(action: Callable[[Ctx], object], then: Callable[[Ctx], list[str]]):
    def setup(ctx: Ctx) -> list[str]:
        action(ctx)
        return then(ctx)

    return setup


def _gone(rel: str) -> Callable[[Ctx], None]:
    def act(ctx: Ctx) -> None:
        target = ctx.seq / rel
        shutil.rmtree(target) if target.is_dir() else target.unlink()

    return act


def _next1(m: dict) -> None:
    m["next_frame"] = 1


def _zero(m: dict) -> None:
    m["table_sizes"] = {k: 0 for k in m["table_sizes"]}


def _norng(m: dict) -> None:
    del m["rng"]


def _textframe(m: dict) -> None:
    m["next_frame"] = "ten"


def _beyond(m: dict) -> None:
    m["next_frame"] = 99


def _conv_self(ctx: Ctx) -> list[str]:
    _keep(ctx, "seq")
    return ["convert", str(ctx.seq), str(ctx.seq), "--force"]


def _conv_inside(ctx: Ctx) -> list[str]:
    _keep(ctx, "seq")
    return ["convert", str(ctx.seq), str(ctx.seq / "sub"), "--force"]


def _conv_parent(ctx: Ctx) -> list[str]:
    inner = ctx.tmp / "outer" / "seq"
    shutil.copytree(ctx.seq, inner)
    ctx.seq = inner
    _keep(ctx, "seq")
    return ["convert", str(inner), str(ctx.tmp / "outer"), "--force"]


def _out_is_seq(ctx: Ctx) -> list[str]:
    _keep(ctx, "seq")
    return track(ctx, ctx.seq, "--force")


def _refused_untouched(ctx: Ctx, done) -> str | None:
    return seq_untouched(lambda c: _SNAP["seq"])(ctx, done)


def _run_kept(ctx: Ctx, done) -> str | None:
    return run_untouched(_SNAP["run"])(ctx, done)


def _rerun(ctx: Ctx) -> list[str]:
    _SNAP["run"] = snapshot(ctx.run)
    return on_run(ctx)


CASES: tuple[Case, ...] = (
    # 2-8: silent wrong results, data loss
    Case("calibration-in-metres", "2", "refuse", _do(metres, track), no_tracking),
    Case(
        "check-calibration-in-metres", "2", "refuse", _do(metres, lambda c: ["check", str(c.seq)])
    ),
    Case(
        "truth-rows-swapped",
        "3",
        "ok",
        _truth(lambda t: t.iloc[[1, 0, *range(2, len(t))]]),
        swapped_rows_match,
    ),  # fmt: skip
    Case("truth-frame-shift", "3", "refuse", _truth(_shift), no_tracking),
    Case("truth-negative-frames", "3", "refuse", _truth(lambda t: t.assign(frame=t.frame - 1))),
    Case("truth-duplicate-frame", "3", "refuse", _truth(_dup), no_tracking),
    Case("truth-too-few-rows", "3", "refuse", _truth(lambda t: t.iloc[:1]), no_tracking),
    Case("truth-header-only", "3", "refuse", _truth(lambda t: t.iloc[:0]), no_tracking),
    Case(
        "out-in-groundtruth-force",
        "4",
        "refuse",
        lambda c: case_out_in_truth(c, True),
        _refused_untouched,
    ),  # fmt: skip
    Case(
        "out-in-groundtruth",
        "4",
        "refuse",
        lambda c: case_out_in_truth(c, False),
        previous_run_wording,
    ),  # fmt: skip
    Case("out-is-the-sequence-force", "4", "refuse", _out_is_seq, _refused_untouched),
    Case("force-stale-files", "5", "ok", _stale_force, force_clean, needs_run=True),
    Case("resume-fewer-frames", "6", "refuse", case_resume_fewer, _run_kept, needs_run=True),
    Case(
        "resume-extends",
        "6",
        "ok",
        lambda c: on_run(c, "--resume", "--frames", "3"),
        resume_extends,
        needs_run=True,
    ),  # fmt: skip
    Case(
        "convert-humantrack-keeps-all",
        "7",
        "ok",
        lambda c: ["convert", str(c.seq), str(c.tmp / "copy")],
        convert_kept_all,
    ),  # fmt: skip
    Case("convert-onto-itself", "7", "refuse", _conv_self, _refused_untouched),
    Case("convert-inside-source", "7", "refuse", _conv_inside, _refused_untouched),
    Case("convert-onto-parent", "7", "refuse", _conv_parent, _refused_untouched),
    Case(
        "checkpoint-next-frame-early",
        "8",
        "refuse",
        case_checkpoint(_next1),
        _run_kept,
        needs_run=True,
    ),  # fmt: skip
    Case(
        "checkpoint-sizes-zero", "8", "refuse", case_checkpoint(_zero), _run_kept, needs_run=True
    ),  # fmt: skip
    Case(
        "checkpoint-missing-key", "8", "refuse", case_checkpoint(_norng), _run_kept, needs_run=True
    ),  # fmt: skip
    Case(
        "checkpoint-wrong-type",
        "8",
        "refuse",
        case_checkpoint(_textframe),
        _run_kept,
        needs_run=True,
    ),  # fmt: skip
    Case(
        "checkpoint-beyond-sequence",
        "8",
        "refuse",
        case_checkpoint(_beyond),
        _run_kept,
        needs_run=True,
    ),  # fmt: skip
    Case("checkpoint-truncated", "8", "refuse", _truncate_checkpoint, _run_kept, needs_run=True),
    # 9-13: tracebacks
    Case("out-is-a-file", "9", "refuse", _file_out),
    Case("out-under-a-file", "9", "refuse", _under_file),
    Case("garbage-sequence-toml", "9", "refuse", _garbage("sequence.toml")),
    Case("garbage-calibration-toml", "9", "refuse", _garbage("calibration.toml")),
    Case("garbage-truth-joints", "9", "refuse", _garbage("groundtruth/joints.csv")),
    Case("check-garbage-sequence-toml", "9", "refuse", _garbage("sequence.toml", "check")),
    Case(
        "check-no-calibration",
        "10",
        "refuse",
        _do(_gone("calibration.toml"), lambda c: ["check", str(c.seq)]),
    ),  # fmt: skip
    Case("huge-particle-count", "11", "refuse", _set("tracker.apf.particles=99999999999999999999")),
    Case("huge-layer-count", "11", "refuse", _set("tracker.apf.layers=100000000")),
    Case("evaluate-invalid-run-toml", "12", "refuse", _run_toml("sequence = [\n")),
    Case("evaluate-no-sequence-key", "12", "refuse", _run_toml('name = "x"\n')),
    Case("convert-onto-a-file", "13", "refuse", _convert_file, no_partial),
    # 14-16: misleading or inconsistent
    Case("check-plates-of-another-size", "14", "refuse", _plates_size),
    Case("check-video-and-image-folder", "14", "refuse", _both_sources),
    Case(
        "check-damaged-video",
        "14",
        "refuse",
        _do(lambda c: damage_video(c.seq / "video" / "C2.avi"), lambda c: ["check", str(c.seq)]),
        _ffmpeg_quiet,
    ),  # fmt: skip
    Case(
        "resume-before-first-checkpoint",
        "15",
        "refuse",
        _killed_early,
        _killed_early_verify,
        needs_run=True,
    ),  # fmt: skip
    Case(
        "std-track-vs-evaluate",
        "16",
        "ok",
        lambda c: ["evaluate", str(c.run), "--no-write"],
        std_matches,
        needs_run=True,
    ),  # fmt: skip
    Case("delta-list-shorter-than-rig", "16", "refuse", _delta_cycle),
    Case("silhouettes-stale-masks", "16", "ok", _stale_masks, masks_fresh),
    Case("frames-zero", "16", "refuse", lambda c: [*track(c)[:4], "--frames", "0"]),
    Case("levelset-band-below-one", "16", "refuse", _set("silhouette.levelset.band=0.8")),
    # further faults
    Case("missing-camera-video", "new", "refuse", _do(_gone("video/C2.avi"), track)),
    Case("unknown-setting", "new", "refuse", _set("tracker.apf.particle=20")),
    Case("resume-without-run", "new", "refuse", lambda c: track(c, None, "--resume")),
    Case("rerun-without-force", "new", "refuse", _rerun, _run_kept, needs_run=True),
)
