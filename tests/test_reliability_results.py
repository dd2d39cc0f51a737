"""Bad inputs that used to give a silently wrong result or lose data: each is now refused with
one message before any work, or gives the right result (docs/bad-inputs.md)."""

from __future__ import annotations

import io
import json
import shutil

import numpy as np
import pandas as pd
import pytest
from reliability_helpers import copy_sequence, error_lines, snapshot, track

from humantrack.cli import main
from humantrack.jobs.evaluate import evaluate_run


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """A sequence copy and a finished two-frame run of it (never modified: tests copy it)."""
    root = tmp_path_factory.mktemp("reliability_results")
    seq = copy_sequence(root / "seq")
    assert track(seq, root / "run") == 0
    return seq, root / "run"


@pytest.fixture()
def seq(tmp_path):
    return copy_sequence(tmp_path / "seq")


@pytest.fixture()
def run(base, tmp_path):
    shutil.copytree(base[1], tmp_path / "run")
    return tmp_path / "run"


def _refused(capsys, code, *needles):
    err = capsys.readouterr().err
    lines = error_lines(err)
    assert code == 1 and len(lines) == 1, err
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


# --- 2: a calibration in metres -----------------------------------------------------------


def test_calibration_in_metres_is_refused_before_tracking(seq, tmp_path, capsys):
    path = seq / "calibration.toml"
    lines = []
    for line in path.read_text().splitlines():
        if line.startswith("translation = "):
            values = [float(v) / 1000 for v in line.split("[")[1].rstrip("]").split(",")]
            line = "translation = [" + ", ".join(repr(v) for v in values) + "]"
        lines.append(line)
    path.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out"
    _refused(capsys, track(seq, out), "calibration.toml", "metres")
    assert not (out / "joints.csv").exists()


# --- 3: ground truth matched by frame number ---------------------------------------------


def _rewrite_truth(seq, edit):
    path = seq / "groundtruth" / "joints.csv"
    table = pd.read_csv(path)
    edit(table).to_csv(path, index=False)


def test_swapped_truth_rows_give_the_errors_evaluate_gives(seq, tmp_path):
    _rewrite_truth(seq, lambda t: t.iloc[[1, 0, *range(2, len(t))]])
    out = tmp_path / "out"
    assert track(seq, out) == 0
    tracked = pd.read_csv(out / "metrics.csv")["error_3d_mm"].to_numpy()
    recomputed = evaluate_run(out, write=False).table["error_3d_mm"].to_numpy()
    np.testing.assert_allclose(tracked, recomputed, rtol=1e-5)


def _shift(t):
    t["frame"] += 1
    return t


def _duplicate(t):
    t.loc[1, "frame"] = 0
    return t


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (_shift, "frame 0: no row"),
        (_duplicate, "more than once"),
        (lambda t: t.iloc[:1], "frame 1: no row"),
        (lambda t: t.iloc[:0], "no rows"),
        (lambda t: t.assign(frame=t["frame"] - 1), "frame -1"),
    ],
    ids=["shifted", "duplicate", "too-few-rows", "header-only", "negative"],
)
def test_inconsistent_truth_is_refused_before_tracking(seq, tmp_path, capsys, edit, needle):
    _rewrite_truth(seq, edit)
    out = tmp_path / "out"
    _refused(capsys, track(seq, out), "groundtruth/joints.csv", needle)
    assert not (out / "joints.csv").exists()


# --- 4: an output folder inside the sequence ---------------------------------------------


@pytest.mark.parametrize("where", ["groundtruth", "."])
def test_output_inside_the_sequence_is_refused_even_with_force(seq, capsys, where):
    before = snapshot(seq)
    _refused(capsys, track(seq, seq / where, "--force"), "inside the sequence folder")
    assert snapshot(seq) == before


def test_output_inside_the_sequence_is_not_called_a_previous_run(seq, capsys):
    line = _refused(capsys, track(seq, seq / "groundtruth"))
    assert "previous run" not in line


# --- 5: --force starts from an empty run folder ------------------------------------------


def test_force_removes_every_file_of_the_previous_run_only(base, run, capsys):
    (run / "shape.toml").write_text("stale = true\n")  # a run with the radii fit wrote one
    (run / "track.from000010.rrd").write_bytes(b"stale")
    (run / "notes.txt").write_text("mine\n")
    assert track(base[0], run, "--force", "--frames", "1") == 0
    assert not (run / "shape.toml").exists() and not (run / "track.from000010.rrd").exists()
    assert (run / "notes.txt").read_text() == "mine\n"
    assert len(pd.read_csv(run / "metrics.csv")) == 1


# --- 6: --resume with fewer frames than done ---------------------------------------------


def test_resume_with_fewer_frames_than_done_is_refused(base, run, capsys):
    before = snapshot(run)
    _refused(capsys, track(base[0], run, "--resume", "--frames", "1"), "--frames 2")
    assert snapshot(run) == before


# --- 7: convert of a humantrack folder ---------------------------------------------------


def test_convert_of_a_humantrack_folder_keeps_every_file(seq, tmp_path):
    assert main(["convert", str(seq), str(tmp_path / "copy")]) == 0
    assert snapshot(tmp_path / "copy") == snapshot(seq)


@pytest.mark.parametrize("dst", [".", "sub"])
def test_convert_into_its_own_source_is_refused(seq, capsys, dst):
    before = snapshot(seq)
    _refused(capsys, main(["convert", str(seq), str(seq / dst), "--force"]), "source")
    assert snapshot(seq) == before


# --- 8: a damaged checkpoint -------------------------------------------------------------


def _edit_checkpoint(run, edit):
    path = run / "checkpoint.npz"
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays.pop("meta")))
    edit(meta)
    buffer = io.BytesIO()
    np.savez(buffer, meta=np.array(json.dumps(meta)), **arrays)
    path.write_bytes(buffer.getvalue())


def _next_frame_one(meta):
    meta["next_frame"] = 1


def _sizes_zero(meta):
    meta["table_sizes"] = {k: 0 for k in meta["table_sizes"]}


def _no_rng(meta):
    del meta["rng"]


def _text_frame(meta):
    meta["next_frame"] = "ten"


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (_next_frame_one, "table_sizes"),
        (_sizes_zero, "table_sizes"),
        (_no_rng, "'rng'"),
        (_text_frame, "next_frame"),
    ],
    ids=["next-frame-before-the-tables-end", "sizes-zero", "missing-key", "wrong-type"],
)
def test_damaged_checkpoint_is_refused_before_any_file_is_touched(base, run, capsys, edit, needle):
    _edit_checkpoint(run, edit)
    before = snapshot(run)
    _refused(capsys, track(base[0], run, "--resume"), needle)
    assert snapshot(run) == before


def test_truncated_checkpoint_is_refused(base, run, capsys):
    path = run / "checkpoint.npz"
    path.write_bytes(path.read_bytes()[:200])
    before = snapshot(run)
    _refused(capsys, track(base[0], run, "--resume"), "not a readable checkpoint")
    assert snapshot(run) == before
