"""Bad inputs that used to end in a traceback (or leave files behind): each now gets one message
naming the path and what was expected (docs/bad-inputs.md)."""

from __future__ import annotations

import pytest
from reliability_helpers import copy_sequence, error_lines, track

from humantrack.cli import main


@pytest.fixture(scope="module")
def seq(tmp_path_factory):
    """A sequence copy the tests only read."""
    return copy_sequence(tmp_path_factory.mktemp("reliability_errors") / "seq")


def _one_error(capsys, code):
    err = capsys.readouterr().err
    lines = error_lines(err)
    assert code == 1 and len(lines) == 1, err
    return lines[0]


def test_output_folder_that_is_a_file(seq, tmp_path, capsys):
    out = tmp_path / "out"
    out.write_text("a file\n")
    assert "is a file" in _one_error(capsys, track(seq, out))
    assert out.read_text() == "a file\n"


def test_output_folder_under_a_file(seq, tmp_path, capsys):
    (tmp_path / "file").write_text("a file\n")
    line = _one_error(capsys, track(seq, tmp_path / "file" / "out"))
    assert "which is a file" in line


def test_check_without_calibration(seq, tmp_path, capsys):
    folder = copy_sequence(tmp_path / "seq")
    (folder / "calibration.toml").unlink()
    line = _one_error(capsys, main(["check", str(folder)]))
    assert "calibration.toml is missing" in line


def test_huge_particle_count_is_refused_when_the_config_is_read(seq, tmp_path, capsys):
    out = tmp_path / "out"
    code = track(seq, out, "--set", "tracker.apf.particles=99999999999999999999")
    line = _one_error(capsys, code)
    assert "tracker.apf.particles" in line and "at most" in line
    assert not out.exists()  # nothing written


@pytest.mark.parametrize(
    ("text", "needle"),
    [("sequence = [\n", "not a readable run.toml"), ('name = "x"\n', "'sequence'")],
    ids=["invalid-toml", "no-sequence-key"],
)
def test_evaluate_with_a_bad_run_toml(tmp_path, capsys, text, needle):
    (tmp_path / "run.toml").write_text(text)
    assert needle in _one_error(capsys, main(["evaluate", str(tmp_path)]))


def test_convert_onto_a_file_leaves_nothing_behind(seq, tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("a file\n")
    line = _one_error(capsys, main(["convert", str(seq), str(target), "--force"]))
    assert "is a file" in line
    assert target.read_text() == "a file\n"
    assert not (tmp_path / "file.partial").exists()


def test_a_full_disk_under_the_recording_names_the_file_and_the_reason(tmp_path, monkeypatch):
    """Rerun reports a full disk only as 'File-writer thread shut down prematurely': the sink
    turns it into ENOSPC naming the recording when the disk has no room, else EIO."""
    import errno
    import shutil
    from collections import namedtuple

    from humantrack.record import rerun_sink

    class Stopped:
        def flush(self):
            raise RuntimeError("File-writer thread shut down prematurely")

    usage = namedtuple("usage", "total used free")
    path = tmp_path / "track.rrd"
    monkeypatch.setattr(shutil, "disk_usage", lambda _: usage(10, 10, 0))
    with pytest.raises(OSError) as full:
        rerun_sink._flush(Stopped(), path)
    assert full.value.errno == errno.ENOSPC and full.value.filename == str(path)
    assert "no space left on device" in str(full.value)
    monkeypatch.setattr(shutil, "disk_usage", lambda _: usage(10, 0, 10 << 30))
    with pytest.raises(OSError) as other:
        rerun_sink._flush(Stopped(), path)
    assert other.value.errno == errno.EIO and "File-writer thread" in str(other.value)


@pytest.fixture()
def read_only_folder(tmp_path):
    """A folder on a read-only bind mount, which refuses writes even to root (permissions do
    not); skipped where mounting is not allowed."""
    import subprocess

    source, target = tmp_path / "source", tmp_path / "read-only"
    source.mkdir()
    target.mkdir()
    steps = (
        ["mount", "--bind", str(source), str(target)],
        ["mount", "-o", "remount,ro,bind", str(target)],
    )
    for step in steps:
        if subprocess.run(step, capture_output=True).returncode != 0:
            subprocess.run(["umount", str(target)], capture_output=True)
            pytest.skip("cannot make a read-only bind mount here")
    yield target
    subprocess.run(["umount", str(target)], capture_output=True)


def test_a_read_only_output_folder_gets_one_line(read_only_folder, capsys):
    """config --out and track --out into a read-only folder: exit status 1 and one line naming
    the path and the reason, no traceback."""
    from track_helpers import small_sequence

    from humantrack.cli import main

    assert main(["config", "--out", str(read_only_folder / "c.toml")]) == 1
    err = capsys.readouterr().err
    assert "humantrack config: error:" in err and "Read-only file system" in err
    assert "Traceback" not in err
    args = ["track", str(small_sequence()), "--out", str(read_only_folder / "run"), "--frames",
            "1", "--set", "tracker.apf.particles=10", "--set", "tracker.apf.layers=1",
            "--no-record"]  # fmt: skip
    assert main(args) == 1
    err = capsys.readouterr().err
    assert f"{read_only_folder / 'run'}: Read-only file system" in err
    assert "Traceback" not in err
