"""``humantrack batch`` and the executors: finding trials, failures, resume, serial = Dask."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from track_helpers import small_sequence

from humantrack.cli import main
from humantrack.config import load_config
from humantrack.errors import ConfigError, SequenceError
from humantrack.jobs.batch import find_trials
from humantrack.pipeline.executor import Cell, SerialExecutor, make_executor, run_cell

DATA = Path(__file__).resolve().parents[1] / "data"
QUICK = [
    "--frames", "2", "--set", "tracker.apf.particles=20", "--set", "tracker.apf.layers=1",
    "--no-record",
]  # fmt: skip


def _session(tmp_path: Path) -> Path:
    """session/p1/walk1, session/p2/walk2 (copies of the tiny studio clip), a hidden folder."""
    session = tmp_path / "session"
    for name in ("p1/walk1", "p2/walk2"):
        shutil.copytree(small_sequence(), session / name)
    (session / "_notes").mkdir()
    shutil.copytree(small_sequence(), session / "_notes" / "old")
    return session


def test_trials_are_found_nested_and_in_pose2sim_sessions(tmp_path):
    session = _session(tmp_path)
    pose2sim = session / "p3"
    shutil.copytree(DATA / "pose2sim-demo" / "calibration", pose2sim / "calibration")
    (pose2sim / "balancing" / "videos").mkdir(parents=True)
    (pose2sim / "balancing" / "pose-3d").mkdir()
    (pose2sim / "balancing" / "pose-3d" / "b.trc").write_text("x")
    (pose2sim / "static" / "videos").mkdir(parents=True)
    trials = find_trials(session)
    assert [t.name for t in trials] == ["p1/walk1", "p2/walk2", "p3/balancing", "p3/static"]
    assert [t.layout for t in trials] == ["humantrack", "humantrack", "anipose", "anipose"]
    assert trials[2].reference == (pose2sim / "balancing" / "pose-3d").resolve()
    assert trials[3].reference is None
    # a single trial is a session of one
    assert [t.name for t in find_trials(session / "p1" / "walk1")] == ["walk1"]


def test_a_folder_without_trials_says_what_it_expected(tmp_path):
    (tmp_path / "empty" / "x").mkdir(parents=True)
    with pytest.raises(SequenceError, match="no trial found"):
        find_trials(tmp_path / "empty")


def test_a_failed_trial_does_not_stop_the_others_and_resume_skips_complete_ones(tmp_path, capsys):
    session = _session(tmp_path)
    broken = session / "p2" / "broken"
    shutil.copytree(small_sequence(), broken)
    (broken / "calibration.toml").write_text("not toml [", encoding="utf-8")
    out = tmp_path / "out"
    assert main(["batch", str(session), "--out", str(out), *QUICK]) == 1
    table = pd.read_csv(out / "batch.csv", keep_default_na=False)
    assert list(table["trial"]) == ["p1/walk1", "p2/broken", "p2/walk2"]
    assert list(table["status"]) == ["tracked", "failed", "tracked"]
    assert "calibration.toml" in table.loc[1, "message"]
    assert list(table["frames"]) == [2, 0, 2]
    assert (out / "p1" / "walk1" / "joints.csv").is_file()
    assert float(table.loc[0, "mean_error_3d_mm"]) > 0
    first = (out / "p1" / "walk1" / "joints.csv").read_bytes()

    shutil.rmtree(broken)
    assert main(["batch", str(session), "--out", str(out), *QUICK, "--resume"]) == 0
    table = pd.read_csv(out / "batch.csv")
    assert list(table["status"]) == ["complete, skipped", "complete, skipped"]
    assert (out / "p1" / "walk1" / "joints.csv").read_bytes() == first
    # a longer run resumes from the checkpoint and keeps the frames already tracked
    longer = [a if a != "2" else "3" for a in QUICK]
    assert main(["batch", str(session), "--out", str(out), *longer, "--resume"]) == 0
    table = pd.read_csv(out / "batch.csv")
    assert list(table["status"]) == ["resumed at frame 2"] * 2
    assert list(table["frames"]) == [3, 3]
    assert (out / "p1" / "walk1" / "joints.csv").read_bytes().startswith(first)
    printed = capsys.readouterr().out
    assert "p1/walk1: resumed at frame 2" in printed


def test_the_output_folder_may_not_be_inside_a_trial(tmp_path):
    session = _session(tmp_path)
    code = main(["batch", str(session), "--out", str(session / "p1" / "walk1" / "o"), *QUICK])
    assert code == 1


def _double(x: int) -> int:
    if x < 0:
        raise ValueError("negative")
    return 2 * x


def test_serial_executor_keeps_order_and_reports_failures():
    seen = []
    cells = [Cell("a", _double, (2,)), Cell("b", _double, (-1,)), Cell("c", _double, (5,))]
    outcomes = SerialExecutor().run(cells, seen.append)
    assert [o.key for o in outcomes] == ["a", "b", "c"] == [o.key for o in seen]
    assert [o.value for o in outcomes] == [4, None, 10]
    assert outcomes[1].error.startswith("ValueError: negative (test_batch.py:")
    assert run_cell("x", _double, (1,), {}).ok


def test_executor_choice_is_checked():
    assert make_executor().name == "serial"
    with pytest.raises(ConfigError, match="not both"):
        make_executor(2, "tcp://localhost:8786")
    with pytest.raises(ConfigError, match="0 .serial. or more"):
        make_executor(-1)


def test_missing_dask_names_the_install_command(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_distributed(name, *args, **kwargs):
        if name == "distributed":
            raise ImportError("no distributed")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_distributed)
    with pytest.raises(ConfigError, match=r'pip install "humantrack\[cluster\]"'):
        make_executor(2)


@pytest.fixture(scope="module")
def cluster():
    """One local Dask cluster of 2 workers for the tests that compare it with the serial path."""
    pytest.importorskip("distributed")
    executor = make_executor(workers=2)
    yield executor
    executor.close()


@pytest.mark.slow  # a local cluster's start and two runs on each side: about 40 s
def test_a_cell_gives_the_same_bytes_serially_and_on_a_local_cluster(tmp_path, cluster):
    from humantrack.jobs.batch import batch

    session = _session(tmp_path)
    config = load_config(
        None,
        [
            {"run": {"max_frames": 2}},
            {"tracker": {"apf": {"particles": 20, "layers": 1}}},
            {"output": {"record": False}},
        ],
    )
    serial = batch(session, tmp_path / "serial", config)
    parallel = batch(session, tmp_path / "dask", config, cluster)
    assert list(serial["status"]) == list(parallel["status"]) == ["tracked", "tracked"]
    for trial in ("p1/walk1", "p2/walk2"):
        for table in ("joints.csv", "poses.csv", "views.csv", "metrics.csv", "joints.trc"):
            a = (tmp_path / "serial" / trial / table).read_bytes()
            b = (tmp_path / "dask" / trial / table).read_bytes()
            assert a == b, f"{trial}/{table} differs between serial and Dask"


@pytest.mark.slow  # about 30 s
def test_the_experiment_gives_the_same_errors_serially_and_on_a_local_cluster(tmp_path, cluster):
    from humantrack.jobs.experiment import paper_experiment
    from humantrack.tracking.apf import APFConfig

    def run(out, executor):
        paper_experiment(
            out, clips=("jog",), seeds=(0, 1), max_frames=2, apf=APFConfig(layers=1, particles=20),
            cache_root=tmp_path / "cache", log=lambda _: None, executor=executor,
        )  # fmt: skip
        return (out / "errors.csv").read_bytes(), (out / "summary.csv").read_bytes()

    assert run(tmp_path / "serial", None) == run(tmp_path / "dask", cluster)


def test_shared_backgrounds_pair_the_trials_of_one_rig(tmp_path):
    """--share-backgrounds: each trial gets the others filmed by the same cameras as
    silhouette.background.other_trials; a trial whose camera moved shares with no one."""
    import dataclasses

    from humantrack.camera.calibration_io import read_calibration_toml, write_calibration_toml
    from humantrack.config import TrackConfig
    from humantrack.jobs.batch import find_trials, shared_backgrounds

    session = tmp_path / "session"
    for name in ("a", "b", "moved"):
        shutil.copytree(small_sequence(), session / name)
    cams = read_calibration_toml(session / "moved" / "calibration.toml")
    cams[0] = dataclasses.replace(cams[0], t=np.asarray(cams[0].t) + 100.0)
    write_calibration_toml(session / "moved" / "calibration.toml", cams)
    configs = shared_backgrounds(find_trials(session), tmp_path / "out", TrackConfig())
    other = {k: c.silhouette.background.other_trials for k, c in configs.items()}
    assert other["a"] == (str((session / "b").resolve()),)
    assert other["b"] == (str((session / "a").resolve()),)
    assert other["moved"] == ()
