"""The ``humantrack`` command line: argument parsing, then one library call per subcommand.

One module per command holds its parser and its handler: ``add_parser(sub)`` adds the
command with its options and sets ``run`` as its ``handler``; ``run(args)`` calls the library
(:mod:`humantrack.jobs`) and prints what it did. The options' values are checked while parsing,
by the ``type=`` functions of :mod:`humantrack.cli.argtypes`, so a bad value stops the command
with argparse's message naming the option before any work. Errors of the work itself, an input
the library rejects (:class:`~humantrack.errors.HumantrackError`) or a file the system refuses
(:class:`OSError`), become one line ``humantrack <command>: error: ...`` and exit status 1.
"""

from __future__ import annotations

import argparse
import os
import sys

# FFmpeg's own decoder lines ("[mjpeg @ 0x...] overread 8") would reach the terminal beside the
# one-line errors the readers raise for a damaged frame; quiet them before OpenCV is loaded.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

from humantrack import __version__
from humantrack._jit import tune_openmp
from humantrack.cli import (
    batch,
    check,
    config,
    convert,
    demo,
    evaluate,
    silhouettes,
    synth,
    track,
)
from humantrack.errors import HumantrackError

__all__ = ["main", "build_parser"]

#: The command modules, in the order ``--help`` lists them.
COMMANDS = (demo, synth, silhouettes, track, batch, evaluate, convert, check, config)


def build_parser() -> argparse.ArgumentParser:
    """The ``humantrack`` parser with every command (see :data:`COMMANDS`)."""
    parser = argparse.ArgumentParser(
        prog="humantrack",
        description="Markerless multi-view articulated human motion capture.",
    )
    parser.add_argument("--version", action="version", version=f"humantrack {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def _os_error_line(exc: OSError) -> str:
    """``<path>: <strerror>`` of an error the system raised (the destination of a rename, which
    is the path the user named; an atomic write's temporary file is the source)."""
    path = exc.filename2 if exc.filename2 is not None else exc.filename
    reason = exc.strerror or str(exc)
    return reason if path is None else f"{path}: {reason}"


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``humantrack`` console script.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 done, 1 an error (one line on standard error), 2 no command,
        130 interrupted. Bad options exit through argparse (``SystemExit(2)``).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    tune_openmp()
    try:
        return args.handler(args)
    except HumantrackError as exc:
        print(f"humantrack {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"humantrack {args.command}: error: {_os_error_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"humantrack {args.command}: interrupted", file=sys.stderr)
        return 130
