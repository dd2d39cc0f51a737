"""``humantrack config``: print (or write) the documented default settings of ``track``
(:func:`humantrack.config.default_toml`)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``config`` command and its options to the subcommands ``sub``."""
    config = sub.add_parser(
        "config",
        help="print every setting of `track` with its default and description",
        description=(
            "Print the documented default configuration of `humantrack track` as TOML (generated "
            "from the settings' dataclasses, so every setting appears). Save it, keep the keys "
            "you change, and pass it with --config."
        ),
    )
    config.set_defaults(handler=run)
    config.add_argument("--out", type=Path, default=None, help="write to this file instead")


def run(args: argparse.Namespace) -> int:
    """Print the defaults, or write them to ``--out``."""
    from humantrack.config import default_toml
    from humantrack.fileio import atomic_write_text

    text = default_toml()
    if args.out is None:
        print(text, end="")
    else:
        atomic_write_text(args.out, text)
        print(f"defaults written to {args.out}")
    return 0
