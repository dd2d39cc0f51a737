"""`humantrack track` and `humantrack evaluate` on a tiny studio sequence: every output, parsed."""

from __future__ import annotations

import tomllib

import numpy as np
import pandas as pd
import pytest
from track_helpers import FRAMES, TINY, small_sequence

from humantrack.body.layout import DOF_NAMES, MARKER_NAMES
from humantrack.cli import main
from humantrack.config import ConfigError
from humantrack.io.reference import read_trc
from humantrack.io.tables import (
    joint_columns,
    read_confidence_csv,
    read_joints_csv,
    read_states_csv,
)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    seq = small_sequence()
    out = tmp_path_factory.mktemp("track") / "run"
    assert main(["track", str(seq), "--out", str(out), "--seed", "3", *TINY]) == 0
    return seq, out


def test_track_writes_every_output(run):
    _, out = run
    for name in (
        "joints.csv", "poses.csv", "views.csv", "metrics.csv", "joints.trc", "config.toml",
        "run.toml", "track.log", "track.rrd", "checkpoint.npz",
    ):  # fmt: skip
        assert (out / name).is_file(), name
    joints = pd.read_csv(out / "joints.csv")
    confidence = ["cost", "explained", "lost", "restarted"]
    assert list(joints.columns) == ["frame", *joint_columns(), *confidence]
    assert len(joints.columns) == 1 + 3 * len(MARKER_NAMES) + 4 and len(joints) == FRAMES
    poses = pd.read_csv(out / "poses.csv")
    assert list(poses.columns) == ["frame", *DOF_NAMES, *confidence]
    # The confidence: the same in both tables, the cost the mean of the views' (eq. 7).
    frames, conf = read_confidence_csv(out / "poses.csv")
    cost, explained = conf["cost"], conf["explained"]
    assert list(frames) == list(range(FRAMES))
    np.testing.assert_allclose(joints["cost"], cost, atol=1e-4)
    np.testing.assert_allclose(joints["explained"], explained, atol=1e-4)
    # Measured (seed 3): cost 0.10-0.15, explained 0.83-0.88; a lost track is past 0.35 / 0.55.
    assert np.all((explained > 0.55) & (explained <= 1.0)) and np.all((cost > 0) & (cost < 0.35))
    assert not conf["lost"].any() and not conf["restarted"].any()
    metrics = pd.read_csv(out / "metrics.csv")
    assert list(metrics.columns) == ["frame", "error_3d_mm"] + [
        f"error_2d_px_C{k}" for k in range(1, 5)
    ]
    assert (metrics["error_3d_mm"] > 0).all() and (metrics["error_3d_mm"] < 300).all()
    views = pd.read_csv(out / "views.csv")
    assert np.allclose(views[[f"theta_C{k}" for k in range(1, 5)]].sum(axis=1), 1.0)
    np.testing.assert_allclose(
        views[[f"cost_C{k}" for k in range(1, 5)]].mean(axis=1), cost, atol=1e-5
    )
    # The project's own readers accept the tables.
    frames, markers = read_joints_csv(out / "joints.csv")
    assert markers.shape == (FRAMES, 15, 3) and list(frames) == list(range(FRAMES))
    assert read_states_csv(out / "poses.csv")[1].shape == (FRAMES, len(DOF_NAMES))
    config = tomllib.loads((out / "config.toml").read_text())
    assert config["run"]["seed"] == 3 and config["tracker"]["apf"]["particles"] == 30
    info = tomllib.loads((out / "run.toml").read_text())
    assert info["complete"] and info["frames"] == FRAMES
    assert "mean 3-D error" in (out / "track.log").read_text()


def test_trc_header_is_opensims(run):
    _, out = run
    lines = (out / "joints.trc").read_text().splitlines()
    assert lines[0].split("\t")[:3] == ["PathFileType", "4", "(X/Y/Z)"]
    assert lines[1].split("\t") == [
        "DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units", "OrigDataRate",
        "OrigDataStartFrame", "OrigNumFrames",
    ]  # fmt: skip
    assert lines[2].split("\t") == [
        "60.00",
        "60.00",
        str(FRAMES),
        "15",
        "mm",
        "60.00",
        "1",
        str(FRAMES),
    ]
    assert lines[3].split("\t")[:3] == ["Frame#", "Time", "pelvis"]
    assert lines[4].split("\t")[2:5] == ["X1", "Y1", "Z1"]
    rows = [line.split("\t") for line in lines[6:]]
    assert len(rows) == FRAMES and all(len(r) == 2 + 45 for r in rows)
    joints = pd.read_csv(out / "joints.csv")
    # Y up, as OpenSim and Pose2Sim: TRC (X, Y, Z) = world (y, z, x), in mm.
    assert [float(v) for v in rows[1][2:5]] == pytest.approx(
        [joints["pelvis_y"][1], joints["pelvis_z"][1], joints["pelvis_x"][1]]
    )
    assert float(rows[1][3]) > 500  # the pelvis is up, on the TRC's Y axis
    assert float(rows[1][1]) == pytest.approx(1 / 60, abs=1e-6)
    back = read_trc(out / "joints.trc")  # our reader undoes the axes
    assert back.names == MARKER_NAMES and back.rate == 60.0
    np.testing.assert_allclose(back.points, read_joints_csv(out / "joints.csv")[1], atol=1e-4)


def test_trc_can_keep_z_up(run, tmp_path):
    _, out = run
    from humantrack.config import load_config, parse_override
    from humantrack.pipeline.tables import write_trc

    config = load_config(None, [parse_override("output.trc_axes=z_up")])
    write_trc(tmp_path / "z.trc", out / "joints.csv", 60.0, axes=config.output.trc_axes)
    rows = (tmp_path / "z.trc").read_text().splitlines()[6:]
    joints = pd.read_csv(out / "joints.csv")
    assert [float(v) for v in rows[0].split("\t")[2:5]] == pytest.approx(
        [joints["pelvis_x"][0], joints["pelvis_y"][0], joints["pelvis_z"][0]]
    )
    with pytest.raises(ConfigError, match="expected one of y_up, z_up, found 'x_up'") as e:
        load_config(None, [parse_override("output.trc_axes=x_up")])
    assert e.value.field == "output.trc_axes"


def test_evaluate_recomputes_the_same_metrics(run, capsys):
    _, out = run
    before = (out / "metrics.csv").read_bytes()
    assert main(["evaluate", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "3-D error: mean" in printed and "C4" in printed
    assert (out / "metrics.csv").read_bytes() == before


def test_same_seed_gives_identical_results_and_a_folder_is_not_overwritten(run, tmp_path, capsys):
    seq, out = run
    again = tmp_path / "again"
    assert main(["track", str(seq), "--out", str(again), "--seed", "3", "--no-record", *TINY]) == 0
    for name in ("joints.csv", "poses.csv", "views.csv", "metrics.csv", "joints.trc"):
        assert (again / name).read_bytes() == (out / name).read_bytes(), name
    assert not (again / "track.rrd").exists()
    assert main(["track", str(seq), "--out", str(again), *TINY]) == 1
    assert "--resume" in capsys.readouterr().err


def _without(tmp_path, *names: str):
    import shutil

    seq = tmp_path / "seq"
    shutil.copytree(small_sequence(), seq)
    for name in names:
        (seq / name).unlink()
    return seq


def test_track_without_a_first_frame_state_starts_from_the_first_frames_joints(tmp_path):
    """The segment lengths from the markers, the radii, hands and feet from the given height."""
    seq = _without(tmp_path, "groundtruth/states.csv", "groundtruth/shape.toml")
    out = tmp_path / "o"
    height = ["--set", "subject.height_mm=1700"]
    assert main(["track", str(seq), "--out", str(out), "--no-record", *height, *TINY]) == 0
    log = (out / "track.log").read_text()
    assert "start: joints (no first-frame state in groundtruth/states.csv" in log
    assert "start from init_joints.csv: fitted the body's segment lengths and the state" in log
    start = tomllib.loads((out / "start.toml").read_text())
    assert start["start"] == "joints" and start["lengths_fitted"]
    assert 1400 < start["marker_stature_mm"] < 2000 and start["residual_mean_mm"] < 20
    assert start["stature_mm"] == 1700 and start["stature_source"] == "subject.height_mm"
    assert start["views"] == ["C1", "C2", "C3", "C4"]
    assert set(start["state"]) == set(DOF_NAMES)
    assert (out / "start_shape.toml").is_file()
    info = tomllib.loads((out / "run.toml").read_text())
    assert info["start"] == "joints" and info["start_warnings"] == []
    metrics = pd.read_csv(out / "metrics.csv")
    assert len(metrics) == FRAMES and (metrics["error_3d_mm"] < 300).all()


def test_track_without_a_first_frame_state_or_joints_starts_automatically(tmp_path):
    seq = _without(tmp_path, "groundtruth/states.csv", "groundtruth/shape.toml", "init_joints.csv")
    out = tmp_path / "o"
    assert main(["track", str(seq), "--out", str(out), "--no-record", *TINY]) == 0
    log = (out / "track.log").read_text()
    assert (
        "start: auto (no first-frame state in groundtruth/states.csv and no init_joints.csv)" in log
    )
    assert "automatic start: pelvis at" in log
    start = tomllib.loads((out / "start.toml").read_text())
    assert start["start"] == "auto"
    assert start["default_body"] and 1400 < start["stature_mm"] < 2000
    assert set(start["state"]) == set(DOF_NAMES)
    assert (out / "start_shape.toml").is_file()  # the default body, for --resume
    assert tomllib.loads((out / "run.toml").read_text())["start"] == "auto"
    metrics = pd.read_csv(out / "metrics.csv")  # the joints' ground truth is still there
    assert len(metrics) == FRAMES and (metrics["error_3d_mm"] < 300).all()


def test_the_views_agreement_on_filters_the_automatic_start_and_the_track(tmp_path):
    """``region.agreement.enabled = true``: frame 0's silhouettes (and the heading frames) are
    limited before the automatic start, the run completes and the log says what was cut."""
    seq = _without(tmp_path, "groundtruth/states.csv", "groundtruth/shape.toml", "init_joints.csv")
    out = tmp_path / "o"
    on = ["--set", "region.agreement.enabled=true"]
    assert main(["track", str(seq), "--out", str(out), "--no-record", *on, *TINY]) == 0
    log = (out / "track.log").read_text()
    assert "frame 0: the views' agreement removed" in log
    assert "the views' agreement removed, over the frames tracked:" in log
    assert "automatic start: pelvis at" in log
    metrics = pd.read_csv(out / "metrics.csv")
    assert len(metrics) == FRAMES and (metrics["error_3d_mm"] < 300).all()


def test_a_lost_track_restarts_from_the_automatic_start(tmp_path):
    """A first-frame state 1000 mm off the person: frame 0's estimate is lost (lost_frames = 1),
    the tracker restarts there from the automatic start, and the tables and the log say so."""
    seq = _without(tmp_path)
    states = pd.read_csv(seq / "groundtruth" / "states.csv")
    states.loc[0, "root_tx"] += 1000.0
    states.to_csv(seq / "groundtruth" / "states.csv", index=False)
    out = tmp_path / "o"
    extra = ["--frames", "2", "--set", "tracker.lost_frames=1"]
    assert main(["track", str(seq), "--out", str(out), "--no-record", *extra, *TINY]) == 0
    frames, conf = read_confidence_csv(out / "joints.csv")
    assert list(conf["restarted"]) == [True, False]
    log = (out / "track.log").read_text()
    assert "frame 0: the track is lost" in log and "frame 0: restarted at pelvis" in log
    metrics = pd.read_csv(out / "metrics.csv")
    # Measured (seed 0, 2026-12-22): 53 mm at frame 0 after the restart; 787 with
    # tracker.restart_lost=false.
    assert metrics["error_3d_mm"][0] < 200.0, metrics


def test_start_warnings_go_to_the_log_start_toml_and_run_toml(tmp_path):
    """A height given beside groundtruth/shape.toml is not used, and the run says so."""
    seq = small_sequence()
    out = tmp_path / "o"
    extra = ["--frames", "1", "--set", "subject.height_mm=1700"]
    assert main(["track", str(seq), "--out", str(out), "--no-record", *extra, *TINY]) == 0
    said = "subject.height_mm = 1700 is not used: groundtruth/shape.toml gives the body"
    assert f"start: {said}" in (out / "track.log").read_text()
    info = tomllib.loads((out / "run.toml").read_text())
    assert info["start"] == "truth" and info["start_warnings"] == [said]
    assert tomllib.loads((out / "start.toml").read_text())["warnings"] == [said]


def test_progress_is_quiet_off_a_terminal():
    import io

    from humantrack.progress import Progress

    stream = io.StringIO()
    Progress(stream)("tracked", 1, 2)
    assert stream.getvalue() == ""
    Progress(stream, enabled=True)("tracked", 2, 2)
    assert "2/2 frames" in stream.getvalue()
