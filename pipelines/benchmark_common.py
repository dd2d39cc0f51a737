"""Shared pieces of the benchmark suite (``pipelines/benchmark.py``): timing, the studio clip,
tables and CSV."""

from __future__ import annotations

import csv
import os
import platform
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numba
import numpy as np

from humantrack.io.sequence import Sequence
from humantrack.jobs.studio import synthesize_default
from humantrack.tracking.body_model import default_sigma


def median_seconds(fn: Callable[[], object], repeats: int, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def machine_line() -> str:
    """What the figures were measured on: CPU, cores, Numba's threads and layer, load."""
    return (
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"numba threads {numba.get_num_threads()} ({numba.threading_layer()}); load average "
        f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}"
    )


class Clip:
    """A studio clip: cameras, body shape, true states and joints, true person masks."""

    def __init__(self, name: str, frames: int) -> None:
        (folder,) = synthesize_default(clips=[name], record=False)
        seq = Sequence(folder)
        shape = seq.ground_truth_shape()
        states = seq.ground_truth_states()
        joints = seq.ground_truth_joints()
        if shape is None or states is None or joints is None:
            raise SystemExit(f"{folder}: the benchmark needs the studio's ground truth")
        self.name = name
        self.sequence = seq
        self.cameras = seq.cameras
        self.shape = shape
        n = min(frames, len(states[0]))
        self.states = states[1][:n]
        self.joints = joints[1][:n]
        self.masks = [
            [seq.ground_truth_mask(c.name, int(f)) for c in self.cameras] for f in states[0][:n]
        ]

    def particles(self, n: int, seed: int = 0) -> np.ndarray:
        """``n`` states around the first true state, spread by one frame's diffusion."""
        rng = np.random.default_rng(seed)
        return self.states[0] + rng.normal(size=(n, self.states.shape[1])) * default_sigma()


@contextmanager
def replaced(module: object, name: str, value: object) -> Iterator[None]:
    """Set ``module.name`` to ``value`` for the duration (where the library looks it up)."""
    original = getattr(module, name)
    setattr(module, name, value)
    try:
        yield
    finally:
        setattr(module, name, original)


def timer(fn: Callable, bucket: list[float]) -> Callable:
    """``fn`` that adds its wall time to ``bucket[0]``."""

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            bucket[0] += time.perf_counter() - t0

    return timed


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


def print_table(title: str, rows: list[dict], ms_keys: tuple[str, ...] = ()) -> None:
    """Print rows as an aligned table; keys in ``ms_keys`` shown in milliseconds."""
    print(f"\n{title}", flush=True)
    keys = list(rows[0])
    cells = [[k + (" (ms)" if k in ms_keys else "") for k in keys]]
    for r in rows:
        cells.append([_fmt(1e3 * r[k] if k in ms_keys and r[k] != "" else r[k]) for k in keys])
    widths = [max(len(c[i]) for c in cells) for i in range(len(keys))]
    for c in cells:
        print("  " + "  ".join(s.rjust(wd) for s, wd in zip(c, widths, strict=True)), flush=True)


def write_csv(path: Path, rows: list[dict]) -> None:
    """Rows as CSV (times in seconds, as measured)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({k: _fmt(v) for k, v in r.items()} for r in rows)
