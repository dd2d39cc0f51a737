"""Run bad inputs and faults against the ``humantrack`` command line and classify each outcome.

Every case copies a small sequence folder (and, when it needs one, a finished two-frame run of
it) into a temporary folder, damages the copy, runs one command as a subprocess and classifies
what happened:

- ``clear message``: refused with exit status != 0 and exactly one ``error:`` line (for
  ``check``, a report ending in ``result: FAILED``), no traceback, nothing protected changed;
- ``correct``: a case that must succeed did, with the right result;
- ``traceback``: Python's traceback reached the user;
- ``silent wrong``: exit status 0 although the input is bad, or a result that disagrees with
  the inputs;
- ``misleading``: refused, but the message points elsewhere (or more than one error line);
- ``data loss``: a file of the sequence or of the previous run was changed or removed.

Usage (the counts go to standard output, one line per case, then the totals)::

    humantrack synth --clips jog --frames 5 --out /tmp/studio --no-record
    PYTHONPATH=. python pipelines/bad_inputs.py /tmp/studio/jog-first5
    PYTHONPATH=. python pipelines/bad_inputs.py /tmp/studio/jog-first5 --code /path/to/checkout

``--code`` runs the commands with another checkout of the package first on the path (to count
the outcomes before a change); ``--only`` runs the cases whose name contains the text.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bad_input_cases import CASES, QUICK, Case, Ctx  # noqa: E402


def classify(
    case: Case, ctx: Ctx, done: subprocess.CompletedProcess, command: str
) -> tuple[str, str]:
    """(category, the line that shows it) of one finished case (see the module notes)."""
    err_lines = [line for line in done.stderr.splitlines() if "error:" in line]
    shown = err_lines[0] if err_lines else (done.stdout.strip().splitlines() or [""])[-1]
    if "Traceback (most recent call last)" in done.stderr:
        return "traceback", done.stderr.strip().splitlines()[-1]
    verdict = case.verify(ctx, done) if case.verify is not None else None
    if verdict is not None:
        kind, why = verdict.split(": ", 1)
        return kind, why
    if case.expect == "ok":
        return ("correct", shown) if done.returncode == 0 else ("misleading", shown)
    if done.returncode == 0:
        return "silent wrong", "exit status 0: " + shown
    if command == "check" and "result: FAILED" in done.stdout and not err_lines:
        fails = [line for line in done.stdout.splitlines() if line.startswith("[fail]")]
        return "clear message", fails[0] if fails else "result: FAILED"
    if len(err_lines) == 1:
        return "clear message", err_lines[0]
    return "misleading", f"{len(err_lines)} error lines: {shown}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sequence", type=Path, help="a small studio sequence folder")
    parser.add_argument("--code", type=Path, default=None, help="checkout to run the CLI from")
    parser.add_argument("--only", default=None, help="run the cases whose name contains this")
    args = parser.parse_args()
    code = args.code or Path(__file__).resolve().parents[1]
    env = {**os.environ, "PYTHONPATH": str(code.resolve())}
    env.pop("OPENCV_FFMPEG_LOGLEVEL", None)
    os.environ["BAD_INPUTS_CODE"] = str(code.resolve())

    def cli(argv: list[str]) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "humantrack", *argv],
            capture_output=True,
            text=True,
            env=env,
            cwd=cwd,  # not the checkout: python -m puts the working folder first on the path
            timeout=1800,
        )

    cases = [c for c in CASES if args.only is None or args.only in c.name]
    with tempfile.TemporaryDirectory(prefix="bad_inputs_") as work:
        work = Path(work)
        cwd = work / "cwd"
        cwd.mkdir()
        base_seq = work / "base" / "seq"
        shutil.copytree(args.sequence, base_seq)
        base_run = work / "base" / "run"
        if any(c.needs_run for c in cases):
            done = cli(["track", str(base_seq), "--out", str(base_run), *QUICK])
            if done.returncode != 0:
                print(done.stderr, file=sys.stderr)
                return 1
        counts: Counter[str] = Counter()
        for i, case in enumerate(cases):
            folder = work / f"case{i:02d}"
            seq = folder / "seq"
            shutil.copytree(base_seq, seq)
            run = None
            if case.needs_run:  # the run's fingerprint names the base sequence: track that one
                run = folder / "run"
                shutil.copytree(base_run, run)
                seq = base_seq
            tmp = folder / "tmp"
            tmp.mkdir()
            ctx = Ctx(seq, run, tmp)
            argv = case.setup(ctx)
            done = cli(argv)
            kind, line = classify(case, ctx, done, argv[0])
            counts[kind] += 1
            print(f"{case.item:>4} {case.name:<34} {kind:<14} {line[:150]}", flush=True)
            shutil.rmtree(folder, ignore_errors=True)
        print(f"{len(cases)} cases: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
