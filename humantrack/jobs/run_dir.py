"""The output folder of ``humantrack track``: which folders are refused, what ``--force`` removes.

Rules, checked before any file is written:

- The output folder may not be a file, lie under a file, equal a sequence folder or lie inside
  the sequence folder being tracked (its ground truth would be overwritten). These refusals hold
  with ``--force`` too.
- A folder holding a previous run (any file of :data:`RUN_FILES`) is refused unless ``--resume``
  (continue from its checkpoint) or ``--force`` (start again) is given.
- ``--force`` removes exactly the files a run writes (:data:`RUN_FILES`, the recordings of
  resumed runs ``track.from*.rrd`` and atomic writes' temporary files ``.<name>.tmp<pid>``), so
  the run starts from an empty run folder; any other file in the folder is left alone.
- ``--resume`` in a folder without a checkpoint says whether a run stopped before its first
  checkpoint (start again with ``--force``) or there is no run at all.
"""

from __future__ import annotations

from pathlib import Path

from humantrack.errors import InputError

__all__ = ["RUN_FILES", "check_out_dir", "previous_run_files", "clear_run_files", "no_checkpoint"]

#: Every file a tracking run writes into its folder (besides ``track.from<NNNNNN>.rrd``).
RUN_FILES: tuple[str, ...] = (
    "config.toml",
    "run.toml",
    "joints.csv",
    "poses.csv",
    "views.csv",
    "metrics.csv",
    "joints.trc",
    "checkpoint.npz",
    "start.toml",
    "start_shape.toml",
    "shape.toml",
    "track.log",
    "track.rrd",
)


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def check_out_dir(out: str | Path, sequence_root: str | Path) -> None:
    """Refuse an output folder that is a file, lies under a file or is (inside) a sequence.

    Parameters
    ----------
    out : str or Path
        The output folder (it need not exist).
    sequence_root : str or Path
        The sequence folder being tracked.

    Raises
    ------
    InputError
        Naming the folder and what was expected.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError("the output folder is a file: expected a folder (or a new name)", path=out)
    for parent in out.absolute().parents:
        if parent.exists() and not parent.is_dir():
            raise InputError(
                f"the output folder lies under {parent}, which is a file: expected a folder",
                path=out,
            )
    resolved, seq = out.resolve(), Path(sequence_root).resolve()
    if _inside(resolved, seq):
        raise InputError(
            f"the output folder is inside the sequence folder {seq}, whose files it could "
            "overwrite: choose a folder outside it (e.g. out/track/<name>)",
            path=out,
        )
    for folder in (resolved, *resolved.parents):
        if (folder / "sequence.toml").is_file():
            raise InputError(
                f"the output folder is inside the sequence folder {folder}: choose a folder "
                "outside any sequence",
                path=out,
            )


def previous_run_files(out: str | Path) -> list[Path]:
    """The files of :data:`RUN_FILES` (and resumed recordings, temporary files) in ``out``."""
    out = Path(out)
    if not out.is_dir():
        return []
    found = [out / name for name in RUN_FILES if (out / name).is_file()]
    found += sorted(out.glob("track.from*.rrd"))
    found += [p for name in RUN_FILES for p in sorted(out.glob(f".{name}.tmp*"))]
    return found


def clear_run_files(out: str | Path) -> list[Path]:
    """Remove every file a run writes from ``out`` (``--force``); returns what was removed."""
    removed = previous_run_files(out)
    for path in removed:
        path.unlink(missing_ok=True)
    return removed


def no_checkpoint(out: str | Path, checkpoint: str | Path) -> InputError:
    """The error of ``--resume`` in ``out`` when ``checkpoint`` does not exist."""
    if previous_run_files(out):
        return InputError(
            "nothing to resume: the run in this folder stopped before its first checkpoint; "
            "start it again with --force",
            path=checkpoint,
        )
    return InputError(
        "nothing to resume: no run in this folder (run without --resume to start one)",
        path=checkpoint,
    )
