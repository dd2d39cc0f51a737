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
