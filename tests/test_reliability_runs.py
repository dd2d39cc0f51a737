"""Misleading or inconsistent outcomes, now consistent: check fails what track refuses, a run
stopped before its first checkpoint names --force, run.toml follows every checkpoint, track and
evaluate print the same std, no list is reused in a cycle, no stale masks, FFmpeg stays quiet
(docs/bad-inputs.md)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest
from reliability_helpers import copy_sequence, error_lines, track

from humantrack.cli import main
from humantrack.config import load_config, parse_override
from humantrack.jobs.check import check_sequence
from humantrack.jobs.evaluate import evaluate_run
from humantrack.jobs.track import run_track

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture()
def seq(tmp_path):
    return copy_sequence(tmp_path / "seq")


def _write_video(path, frames):
    h, w = frames[0].shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 60.0, (w, h))
    for f in frames:
        writer.write(f)
    writer.release()


def test_check_fails_plates_of_another_size(seq):
    plates = seq / "background" / "C1.avi"
    _write_video(plates, [np.full((240, 320, 3), 90, np.uint8)] * 3)
    report = check_sequence(seq, overlays=False)
    assert not report.ok
    assert any("background plates are 320x240" in f.message for f in report.findings)


def test_check_fails_a_camera_with_a_video_and_an_image_folder(seq):
    (seq / "images" / "C2").mkdir(parents=True)
    shutil.copy(seq / "groundtruth" / "masks" / "C2" / "000000.png", seq / "images" / "C2")
    report = check_sequence(seq, overlays=False)
    assert not report.ok
    assert any("more than one frame source" in f.message for f in report.findings)


def _damage(path):
    with open(path, "r+b") as fh:  # zero a stretch in the middle of the video
        fh.seek(30000)
        fh.write(bytes(40000))


@pytest.mark.slow  # about 50 s: a track run in a subprocess on a damaged video
def test_ffmpeg_decoder_lines_stay_off_the_terminal(seq, tmp_path):
    video = tmp_path / "damaged.avi"
    shutil.copy(seq / "video" / "C2.avi", video)
    _damage(video)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    env.pop("OPENCV_FFMPEG_LOGLEVEL", None)
    argv = ["silhouettes", "--video", str(video), "--out", str(tmp_path / "sil"), "--frames", "5"]
    done = subprocess.run(
        [sys.executable, "-m", "humantrack", *argv],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert "Traceback" not in done.stderr and "overread" not in done.stderr, done.stderr


def test_resume_of_a_run_stopped_before_its_first_checkpoint_names_force(seq, tmp_path, capsys):
    out = tmp_path / "out"
    assert track(seq, out) == 0
    (out / "checkpoint.npz").unlink()  # as if killed before the first checkpoint
    capsys.readouterr()
    assert track(seq, out, "--resume") == 1
    lines = error_lines(capsys.readouterr().err)
    assert len(lines) == 1 and "--force" in lines[0] and "first checkpoint" in lines[0]
    assert track(seq, out, "--force") == 0


def test_run_toml_follows_every_checkpoint_and_the_std_matches_evaluate(seq, tmp_path):
    overrides = [
        parse_override(o)
        for o in ("tracker.apf.particles=20", "tracker.apf.layers=1", "tracker.fit_shape=false")
    ]
    config = load_config(
        None, [*overrides, {"run": {"max_frames": 3}, "output": {"record": False}}]
    )
    out = tmp_path / "out"
    seen = []

    def on_frame(packet):
        info = tomllib.loads((out / "run.toml").read_text())
        seen.append((packet.index, info["frames_done"]))

    run_track(seq, out, config, on_frame=on_frame, console=False)
    assert seen == [(0, 1), (1, 2), (2, 3)]
    logged = re.search(r"std ([0-9.]+)\)", (out / "track.log").read_text()).group(1)
    printed = re.search(r"std ([0-9.]+) mm", evaluate_run(out, write=False).summary).group(1)
    assert logged == printed


def test_a_short_per_camera_delta_list_is_refused(seq, tmp_path, capsys):
    code = track(
        seq,
        tmp_path / "out",
        "--method",
        "baseline+equal",
        "--set",
        "silhouette.background.log10_delta_baseline=[80.0, 60.0]",
    )
    lines = error_lines(capsys.readouterr().err)
    assert code == 1 and len(lines) == 1
    assert "log10_delta_baseline" in lines[0] and "4" in lines[0]


def test_silhouettes_into_an_existing_folder_leave_no_stale_masks(seq, tmp_path):
    masks = tmp_path / "out" / "masks"
    masks.mkdir(parents=True)
    (masks / "000099.png").write_bytes(b"stale")
    video = seq / "video" / "C1.avi"
    code = main(
        ["silhouettes", "--video", str(video), "--out", str(tmp_path / "out"), "--frames", "2"]
    )
    assert code == 0
    assert sorted(p.name for p in masks.iterdir()) == ["000000.png", "000001.png"]
