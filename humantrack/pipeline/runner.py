"""The frame-by-frame dataflow: a source of frames, stages that compute, sinks that record.

The runner moves one :class:`FramePacket` at a time through every stage, in order, then hands it
to every sink, and keeps nothing once the sinks are done with it: memory does not grow with the
sequence length. Stages and sinks are plain objects with the methods of :class:`Stage` and
:class:`Sink`; a pipeline script composes them without touching the runner.

Sinks are always closed, also when a stage or the source fails, so that what was written for the
frames already processed is kept (each sink decides how: the Rerun sink streams to its file,
table sinks rename finished files into place).

With ``ahead=n`` the source and the first n stages run for the next frames in a worker thread
while the other stages work on the current one (:class:`~humantrack.pipeline.prefetch.Prefetch`);
a sink wrapped in :class:`~humantrack.pipeline.prefetch.BackgroundSink` writes behind in a thread
of its own. The packets still reach every stage and sink in frame order.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from humantrack.camera import Camera
from humantrack.pipeline.prefetch import Prefetch

__all__ = ["FramePacket", "RunContext", "Stage", "Sink", "Runner", "RunSummary"]


@dataclass
class FramePacket:
    """Everything known about one frame while it moves through the runner.

    Attributes
    ----------
    index : int
        Frame index in the sequence (0-based).
    images : dict of str to (H, W, 3) uint8 ndarray
        Camera images by camera name (empty when the source has none).
    data : dict
        Results added by the source and the stages, by key (documented by each stage).
    """

    index: int
    images: dict[str, np.ndarray] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class RunContext:
    """What every stage and sink may know about the run before the first frame.

    Attributes
    ----------
    name : str
        Sequence or clip name.
    cameras : sequence of Camera
        The calibrated views, in order.
    fps : float
        Frame rate.
    n_frames : int
        Frames the source will deliver (an upper bound when a run may stop early).
    info : dict
        Free-form extras (body shape, configuration, ...).
    """

    name: str
    cameras: Sequence[Camera]
    fps: float
    n_frames: int
    info: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class Stage(Protocol):
    """A computation on one frame: reads and adds entries of ``packet.data``."""

    def process(self, packet: FramePacket) -> None:
        """Compute on one frame, in place."""


@runtime_checkable
class Sink(Protocol):
    """A consumer of finished frames (recorder, table writer, checkpoint)."""

    def open(self, context: RunContext) -> None:
        """Prepare for a run."""

    def write(self, packet: FramePacket) -> None:
        """Record one finished frame."""

    def close(self) -> None:
        """Finish; called once, also after a failure."""


@dataclass(frozen=True)
class RunSummary:
    """What a run did: frames processed and wall time per stage (seconds).

    ``stage_seconds`` holds every stage by class name, ``"source"`` (producing the packets:
    decoding the frames and reading the ground truth) and every sink as
    ``"sink:<class name>"``; with the runner's own bookkeeping they add up to ``seconds``.

    When work overlaps, the source, the stages run ahead and the sinks written behind are
    timed in their worker threads, and the runner's own thread adds ``"wait:source"`` (waiting
    for a prepared packet) and ``"wait:sink:<class name>"`` (waiting for room in a sink's
    queue, and for it to drain at the end); the entries then add up to more than ``seconds``,
    and ``seconds`` less the waits is what the runner's thread spent computing.
    """

    frames: int
    seconds: float
    stage_seconds: dict[str, float]


class Runner:
    """Run a source of packets through stages and sinks, one frame at a time.

    Parameters
    ----------
    context : RunContext
    source : iterable of FramePacket
        Yields packets in frame order (for example from a sequence reader).
    stages : sequence of Stage
    sinks : sequence of Sink
    ahead : int
        Run the source and the first ``ahead`` stages in a worker thread, up to ``depth``
        packets ahead (0: everything in this thread, one frame after the other). Only stages
        that read nothing from earlier frames' results may run ahead.
    depth : int
        Packets the worker may hold ready.
    """

    def __init__(
        self,
        context: RunContext,
        source: Iterable[FramePacket],
        stages: Sequence[Stage] = (),
        sinks: Sequence[Sink] = (),
        ahead: int = 0,
        depth: int = 2,
    ) -> None:
        for obj, kind, method in [(s, "stage", "process") for s in stages] + [
            (s, "sink", "write") for s in sinks
        ]:
            if not callable(getattr(obj, method, None)):
                raise TypeError(f"{type(obj).__name__} is not a {kind}: it has no {method}()")
        if not 0 <= ahead <= len(stages):
            raise ValueError(f"ahead: expected 0 to {len(stages)} stages, got {ahead}")
        self.context = context
        self.source = source
        self.stages = list(stages)
        self.sinks = list(sinks)
        self.ahead = int(ahead)
        self.depth = int(depth)
        self.prefetch: Prefetch | None = None

    def run(self, on_frame: Callable[[FramePacket], None] | None = None) -> RunSummary:
        """Process every packet of the source; returns a :class:`RunSummary`.

        ``on_frame`` is called after the sinks have written each frame (progress reporting).
        """
        timings = {type(s).__name__: 0.0 for s in self.stages}
        timings["source"] = 0.0
        keys = [getattr(s, "timing_key", f"sink:{type(s).__name__}") for s in self.sinks]
        timings |= dict.fromkeys(keys, 0.0)
        start = time.perf_counter()
        frames = 0
        opened: list[Sink] = []
        stages = self.stages
        source_key = "source"
        if self.ahead:
            self.prefetch = Prefetch(self.source, self.stages[: self.ahead], self.depth)
            packets: Iterator[FramePacket] = self.prefetch
            stages, source_key = self.stages[self.ahead :], "wait:source"
            timings[source_key] = 0.0
        else:
            packets = iter(self.source)
        try:
            for sink in self.sinks:
                sink.open(self.context)
                opened.append(sink)
            while True:
                t0 = time.perf_counter()
                packet = next(packets, None)
                timings[source_key] += time.perf_counter() - t0
                if packet is None:
                    break
                for stage in stages:
                    t0 = time.perf_counter()
                    stage.process(packet)
                    timings[type(stage).__name__] += time.perf_counter() - t0
                for sink, key in zip(self.sinks, keys, strict=True):
                    t0 = time.perf_counter()
                    sink.write(packet)
                    timings[key] += time.perf_counter() - t0
                frames += 1
                if on_frame is not None:
                    on_frame(packet)
                del packet
        finally:
            if self.prefetch is not None:
                self.prefetch.close()
            errors = []
            for sink in opened:
                try:
                    sink.close()
                except Exception as exc:  # keep closing the others
                    errors.append(exc)
            for worker in [self.prefetch, *self.sinks]:
                for key, value in getattr(worker, "worker_seconds", dict)().items():
                    timings[key] = timings.get(key, 0.0) + value
            if errors:
                raise errors[0]
        return RunSummary(frames, time.perf_counter() - start, timings)
