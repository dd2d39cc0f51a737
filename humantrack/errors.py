"""Exceptions that tell a person what went wrong and where.

Every error raised for bad input names the file, camera, frame or field involved and says what
was expected and what was found, so that a person can act on it without reading the code.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "HumantrackError",
    "InputError",
    "CalibrationError",
    "ConfigError",
    "MocapError",
    "SequenceError",
]


class HumantrackError(Exception):
    """Base class of every error humantrack raises on purpose."""


class InputError(HumantrackError, ValueError):
    """Bad input data, with where it came from.

    Parameters
    ----------
    message : str
        What was wrong: what was expected and what was found.
    path : str or Path, optional
        The file (or folder) the bad input came from.
    camera : str, optional
        The camera involved.
    frame : int, optional
        The frame index involved.
    field : str, optional
        The field or key involved.
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | Path | None = None,
        camera: str | None = None,
        frame: int | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.path = None if path is None else Path(path)
        self.camera = camera
        self.frame = frame
        self.field = field
        where = []
        if self.path is not None:
            where.append(f"file {self.path}")
        if camera is not None:
            where.append(f"camera {camera!r}")
        if frame is not None:
            where.append(f"frame {frame}")
        if field is not None:
            where.append(f"field {field!r}")
        prefix = ", ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)


class CalibrationError(InputError):
    """A camera calibration that is missing a field or holds an impossible value."""


class ConfigError(InputError):
    """A settings key that does not exist, or a value of the wrong type or out of range."""


class MocapError(InputError):
    """A motion-capture file that cannot be read as documented."""


class SequenceError(InputError):
    """A sequence folder that does not follow docs/sequence-format.md."""
