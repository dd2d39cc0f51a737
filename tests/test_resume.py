"""A run killed part-way and resumed with --resume writes the bytes of an uninterrupted run."""

from __future__ import annotations

import os
import runpy
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest
from track_helpers import FRAMES, TINY, small_sequence

from humantrack._jit import numba_cache_dir
from humantrack.cli import main
from humantrack.config import load_config, parse_override
from humantrack.jobs.track import run_track
from humantrack.pipeline.checkpoint import load_checkpoint

RESULTS = ("joints.csv", "poses.csv", "views.csv", "metrics.csv", "joints.trc")
TRACK_SCRIPT = Path(__file__).resolve().parents[1] / "pipelines" / "track.py"


class Killed(RuntimeError):
    pass


def _config(*extra: str):
    sets = [TINY[i + 1] for i in range(0, len(TINY), 2)] + list(extra)
    return load_config(None, [parse_override(s) for s in sets + ["run.seed=7"]])


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("resume") / "whole"
    run_track(small_sequence(), out, _config("output.record=false"), console=False)
    return out


def _kill_after(k: int):
    def on_frame(packet):
        if packet.index == k - 1:
            raise Killed(f"killed after frame {packet.index}")

    return on_frame


@pytest.mark.parametrize("every", [1, 2])
def test_resume_after_a_crash_equals_an_uninterrupted_run(uninterrupted, tmp_path, every):
    out = tmp_path / "run"
    config = _config("output.record=false", f"output.checkpoint_every={every}")
    with pytest.raises(Killed):
        run_track(small_sequence(), out, config, on_frame=_kill_after(3), console=False)
    ckpt = load_checkpoint(out / "checkpoint.npz")
    assert ckpt.next_frame == (3 if every == 1 else 2)
    assert not (out / "joints.trc").exists()
    result = run_track(small_sequence(), out, config, resume=True, console=False)
    assert result.start == ckpt.next_frame and result.frames == FRAMES
    for name in RESULTS:
        assert (out / name).read_bytes() == (uninterrupted / name).read_bytes(), name
    log = (out / "track.log").read_text()
    assert "resuming from the checkpoint" in log


def test_resume_refuses_other_settings_and_a_missing_checkpoint(tmp_path, capsys):
    out = tmp_path / "run"
    config = _config("output.record=false")
    with pytest.raises(Killed):
        run_track(small_sequence(), out, config, on_frame=_kill_after(2), console=False)
    seq = str(small_sequence())
    assert main(["track", seq, "--out", str(out), "--resume", "--seed", "8", *TINY]) == 1
    assert "other settings" in capsys.readouterr().err
    assert main(["track", seq, "--out", str(tmp_path / "none"), "--resume", *TINY]) == 1
    assert "nothing to resume" in capsys.readouterr().err


def test_resume_after_the_process_is_killed(uninterrupted, tmp_path):
    """SIGKILL a real `humantrack track` process once it has checkpointed, then resume it."""
    out = tmp_path / "run"
    seq = str(small_sequence())
    args = [sys.executable, "-m", "humantrack", "track", seq, "--out", str(out), "--seed", "7"]
    args += [*TINY, "--no-record"]
    # The child reuses this session's compiled kernels: under HUMANTRACK_CACHE (the session's
    # temporary cache) it would compile them all again, which can outlast the deadline below.
    env = dict(os.environ, NUMBA_NUM_THREADS="1", NUMBA_CACHE_DIR=str(numba_cache_dir()))
    proc = subprocess.Popen(args, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    ckpt = Path(out / "checkpoint.npz")
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if ckpt.is_file() and load_checkpoint(ckpt).next_frame >= 2:
            break
        time.sleep(0.05)
    if proc.poll() is not None:
        pytest.skip("the run finished before it could be killed")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / "joints.trc").exists()
    resumed = subprocess.run([*args, "--resume"], env=env, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    for name in RESULTS:
        assert (out / name).read_bytes() == (uninterrupted / name).read_bytes(), name


#: The settings of ``uninterrupted`` (``_config("output.record=false")``) as a settings file.
CUSTOM_TOML = """\
[run]
seed = 7

[tracker.apf]
layers = 2
particles = 30

[output]
record = false
"""


def _script(args: list[str], monkeypatch) -> int:
    """Run ``pipelines/track.py`` with ``args`` as its command line; its exit status."""
    monkeypatch.setattr(sys, "argv", [str(TRACK_SCRIPT), *args])
    with pytest.raises(SystemExit) as stop:
        runpy.run_path(str(TRACK_SCRIPT), run_name="__main__")
    return stop.value.code


def _entry(kind: str, monkeypatch):
    """The track command as the CLI's ``main`` or as the script; returns a callable."""
    if kind == "cli":
        return lambda args: main(["track", *args])
    return lambda args: _script(args, monkeypatch)


@pytest.mark.parametrize("entry", ["cli", "script"])
def test_resume_of_a_custom_config_run_needs_no_config(uninterrupted, tmp_path, monkeypatch, entry):
    """A run started with --config custom.toml resumes from its folder's config.toml alone."""
    import humantrack.jobs.track as track_job

    custom = tmp_path / "custom.toml"
    custom.write_text(CUSTOM_TOML)
    out = tmp_path / "run"
    seq = str(small_sequence())
    track = _entry(entry, monkeypatch)
    whole_run = track_job.run_track
    with monkeypatch.context() as patch:
        patch.setattr(
            track_job,
            "run_track",
            lambda *a, **k: whole_run(*a, **k, on_frame=_kill_after(3), console=False),
        )
        with pytest.raises(Killed):
            track([seq, "--out", str(out), "--config", str(custom)])
    assert load_checkpoint(out / "checkpoint.npz").next_frame == 3
    assert not (out / "joints.trc").exists()
    assert track([seq, "--out", str(out), "--resume"]) == 0
    for name in RESULTS:
        assert (out / name).read_bytes() == (uninterrupted / name).read_bytes(), name
    assert "resuming from the checkpoint" in (out / "track.log").read_text()


def test_the_track_script_has_every_option_of_the_command(tmp_path, monkeypatch):
    out = tmp_path / "run"
    args = [str(small_sequence()), "--out", str(out), "--frames", "2", "--no-record"]
    args += ["--method", "improved+adaptive", *TINY]
    assert _script(args, monkeypatch) == 0
    info = tomllib.loads((out / "run.toml").read_text())
    assert info["frames"] == 2 and info["method"] == "improved+adaptive" and info["complete"]
    assert not (out / "track.rrd").exists()


def test_a_checkpoint_taken_while_a_restart_is_held_off_loads(tmp_path):
    """After a restart that was not kept the doubtful count is negative (hold_off); a checkpoint
    taken then must load with that count, or --resume would refuse its own file."""
    from humantrack.pipeline.checkpoint import Checkpoint, save_checkpoint

    tracker = {
        "particles": np.zeros((3, 4)),
        "theta": np.full(2, 0.5),
        "rng": np.random.default_rng(0).bit_generator.state,
        "doubtful_run": -4,
    }
    path = tmp_path / "checkpoint.npz"
    save_checkpoint(path, Checkpoint(5, {"joints.csv": 10}, tracker, "abc"))
    loaded = load_checkpoint(path)
    assert loaded.tracker["doubtful_run"] == -4 and loaded.next_frame == 5
