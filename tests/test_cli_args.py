"""Bad option values stop a command while its arguments are parsed: argparse's one message
names the option and what was expected, and nothing runs (exit status 2)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from humantrack.cli import COMMANDS, build_parser, main
from humantrack.cli import argtypes as types

#: The commands in the order ``humantrack --help`` has always listed them.
HELP_ORDER = (
    "demo",
    "synth",
    "silhouettes",
    "track",
    "batch",
    "evaluate",
    "convert",
    "check",
    "config",
)


def _refused(argv: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    return capsys.readouterr().err.strip().splitlines()[-1]


@pytest.fixture()
def folder(tmp_path) -> str:
    return str(tmp_path)


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["track", "{d}", "--frames", "0"], "argument --frames: expected a positive whole number"),
        (["synth", "--frames", "0"], "argument --frames: expected a positive whole number"),
        (["silhouettes", "--frames", "0"], "argument --frames: expected a positive whole number"),
        (["demo", "--frames", "-3"], "argument --frames: expected a positive whole number"),
        (["demo", "--seeds", "0"], "argument --seeds: expected a positive whole number, got '0'"),
        (["track", "{d}", "--frames", "2.5"], "argument --frames: expected a positive whole"),
        (["check", "{d}", "--foreground-frames", "0"], "argument --foreground-frames: expected a"),
        (["track", "{d}", "--seed", "-1"], "argument --seed: expected a whole number >= 0"),
        (["synth", "--seed", "x"], "argument --seed: expected a whole number >= 0, got 'x'"),
        (["demo", "--studio-seed", "-1"], "argument --studio-seed: expected a whole number >= 0"),
        (["silhouettes", "--record-frames", "-1"], "argument --record-frames: expected a whole"),
        (["demo", "--clips", "walk,swim"], "argument --clips: unknown clip(s) swim; expected"),
        (["synth", "--clips", ","], "argument --clips: expected comma-separated names from walk"),
        (["convert", "{d}", "{d}/x", "--cameras", ","], "argument --cameras: expected comma-"),
        (["convert", "{d}", "{d}/x", "--frames", "5:2"], "argument --frames: expected START:STOP"),
        (["convert", "{d}", "{d}/x", "--length-unit", "ft"], "argument --length-unit: expected"),
        (["track", "{d}", "--set", "tracker.scale"], "argument --set: expected KEY=VALUE"),
        (["track", "{d}", "--config", "{d}/no.toml"], "argument --config: expected an existing"),
        (["track", "{d}", "--config", "{d}"], "argument --config: expected an existing file"),
        (["synth", "--config", "{d}/no.toml"], "argument --config: expected an existing file"),
        (["synth", "--calibration", "{d}/c.toml"], "argument --calibration: expected an existing"),
        (["silhouettes", "--config", "{d}/s.toml"], "argument --config: expected an existing"),
        (["silhouettes", "--video", "{d}/v.avi"], "argument --video: expected an existing video"),
        (["track", "{d}/none"], "argument SEQUENCE_DIR: expected an existing folder"),
        (["check", "{d}/none"], "argument SEQUENCE_DIR: expected an existing folder"),
        (["evaluate", "{d}/none"], "argument RUN_DIR: expected an existing folder"),
        (["convert", "{d}/none", "{d}/x"], "argument SRC: expected an existing folder"),
    ],
)
def test_a_bad_value_names_the_option_and_what_was_expected(argv, expected, folder, capsys):
    line = _refused([a.format(d=folder) for a in argv], capsys)
    assert line.startswith(f"humantrack {argv[0]}: error: ")
    assert expected in line


def test_frames_zero_is_not_read_as_an_empty_video(capsys):
    line = _refused(["silhouettes", "--video", "bundled", "--frames", "0"], capsys)
    assert line.endswith("argument --frames: expected a positive whole number, got '0'")


def test_a_path_of_the_wrong_kind_says_what_it_is(tmp_path, capsys):
    afile = tmp_path / "seq.txt"
    afile.write_text("")
    line = _refused(["track", str(afile)], capsys)
    assert f"expected an existing folder, got '{afile}' (a file)" in line
    line = _refused(["track", str(tmp_path), "--config", str(tmp_path)], capsys)
    assert f"expected an existing file, got '{tmp_path}' (a folder)" in line


def test_the_types_return_the_parsed_values(tmp_path):
    afile = tmp_path / "a.toml"
    afile.write_text("")
    assert types.positive_int("3") == 3 and types.non_negative_int("0") == 0
    assert types.existing_file(str(afile)) == afile
    assert types.existing_folder(str(tmp_path)) == tmp_path
    assert types.video_source("bundled") == "bundled"
    assert types.video_source(str(afile)) == afile
    assert types.clip_list(" walk, jog,") == ["walk", "jog"]
    assert types.name_list("C1,,C3") == ["C1", "C3"]
    assert types.frame_range("400:") == (400, None) and types.frame_range(":600") == (0, 600)
    assert types.length_unit("cm") == 10.0 and types.length_unit("auto") == "auto"
    assert types.override("tracker.apf.particles=100") == {"tracker": {"apf": {"particles": 100}}}
    for bad in ("0", "-1", "1.5", ""):
        with pytest.raises(argparse.ArgumentTypeError):
            types.positive_int(bad)


def test_every_command_has_its_own_parser_and_handler():
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    names = list(sub.choices)
    assert names == [*HELP_ORDER]
    modules = {Path(m.__file__).stem for m in COMMANDS}
    assert modules == set(names)
    for name, parser in sub.choices.items():
        handler = parser.get_default("handler")
        assert handler.__module__ == f"humantrack.cli.{name}", name
