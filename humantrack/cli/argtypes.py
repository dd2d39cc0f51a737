"""Argparse ``type=`` functions: an option's value is checked as it is parsed.

Each function turns the text of one option into its value or raises
:class:`argparse.ArgumentTypeError`, whose message argparse prints after the option's name:
``humantrack track: error: argument --frames: expected a positive whole number, got '0'``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = [
    "positive_int",
    "non_negative_int",
    "existing_file",
    "existing_folder",
    "video_source",
    "clip_list",
    "name_list",
    "frame_range",
    "length_unit",
    "override",
]


def _whole_number(text: str) -> int | None:
    try:
        return int(text)
    except ValueError:
        return None


def positive_int(text: str) -> int:
    """A whole number >= 1 (a count of frames, seeds, ...)."""
    value = _whole_number(text)
    if value is None or value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """A whole number >= 0 (a seed, or a count where 0 means none)."""
    value = _whole_number(text)
    if value is None or value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return value


def existing_file(text: str) -> Path:
    """The path of a file that exists."""
    path = Path(text)
    if path.is_file():
        return path
    found = "a folder" if path.is_dir() else "not found"
    raise argparse.ArgumentTypeError(f"expected an existing file, got {text!r} ({found})")


def existing_folder(text: str) -> Path:
    """The path of a folder that exists."""
    path = Path(text)
    if path.is_dir():
        return path
    found = "a file" if path.exists() else "not found"
    raise argparse.ArgumentTypeError(f"expected an existing folder, got {text!r} ({found})")


def video_source(text: str) -> Path | str:
    """An existing video file, or ``"bundled"`` for the bundled clip."""
    if text == "bundled":
        return text
    path = Path(text)
    if path.is_file():
        return path
    found = "a folder" if path.is_dir() else "not found"
    raise argparse.ArgumentTypeError(
        f"expected an existing video file or 'bundled', got {text!r} ({found})"
    )


def clip_list(text: str) -> list[str]:
    """Comma-separated names of bundled CMU clips, e.g. ``walk,jog``."""
    from humantrack.datasets import CMU_CLIPS

    clips = [c.strip() for c in text.split(",") if c.strip()]
    unknown = [c for c in clips if c not in CMU_CLIPS]
    expected = f"expected comma-separated names from {', '.join(CMU_CLIPS)}"
    if unknown:
        raise argparse.ArgumentTypeError(f"unknown clip(s) {', '.join(unknown)}; {expected}")
    if not clips:
        raise argparse.ArgumentTypeError(f"{expected}, got {text!r}")
    return clips


def name_list(text: str) -> list[str]:
    """Comma-separated names (at least one), e.g. cameras ``C1,C2,C3``."""
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated names, e.g. C1,C2,C3, got {text!r}"
        )
    return names


def frame_range(text: str) -> tuple[int, int | None]:
    """``START:STOP`` frames, either end may be left out (``400:``, ``:600``)."""
    start, sep, stop = text.partition(":")
    try:
        lo = int(start) if start else 0
        hi = int(stop) if stop else None
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:STOP, e.g. 0:100, got {text!r}") from None
    if not sep or lo < 0 or (hi is not None and hi <= lo):
        raise argparse.ArgumentTypeError(
            f"expected START:STOP with 0 <= START < STOP, got {text!r}"
        )
    return lo, hi


def length_unit(text: str) -> float | str:
    """``auto``, or a unit's length in millimetres (``mm``, ``cm``, ``m``)."""
    units = {"auto": "auto", "mm": 1.0, "cm": 10.0, "m": 1000.0}
    if text not in units:
        raise argparse.ArgumentTypeError(f"expected one of {', '.join(units)}, got {text!r}")
    return units[text]


def override(text: str) -> dict[str, Any]:
    """One ``KEY=VALUE`` setting as a nested dict (:func:`humantrack.config.parse_override`);
    the key and the value are checked later, with the whole configuration."""
    from humantrack.config import parse_override
    from humantrack.errors import HumantrackError

    try:
        return parse_override(text)
    except HumantrackError:
        raise argparse.ArgumentTypeError(
            f"expected KEY=VALUE, e.g. tracker.apf.particles=100, got {text!r}"
        ) from None
