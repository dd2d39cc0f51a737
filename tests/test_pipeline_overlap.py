"""Overlapped work (frames prepared ahead, the recording written behind): the same results as
the serial order, every packet through in order, failures where they happened, memory flat."""

from __future__ import annotations

import threading
import time
import weakref

import pytest
from test_runner_and_recording import rrd_frames
from track_helpers import FRAMES, TINY, small_sequence

from humantrack.cli import main
from humantrack.pipeline.prefetch import BackgroundSink, Prefetch
from humantrack.pipeline.runner import FramePacket, RunContext, Runner


class Live:
    """A source of toy packets that remembers, weakly, every packet still alive."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.refs: list[weakref.ref] = []

    def __iter__(self):
        for i in range(self.n):
            packet = FramePacket(i)
            self.refs.append(weakref.ref(packet))
            yield packet

    def alive(self) -> int:
        """Packets made and not yet freed."""
        return sum(r() is not None for r in self.refs)


class Square:
    """Depends on its packet alone: may run ahead."""

    def process(self, packet: FramePacket) -> None:
        packet.data["square"] = packet.index**2


class Running:
    """Depends on the frames before (a running sum, like the tracker's state)."""

    def __init__(self) -> None:
        self.total = 0

    def process(self, packet: FramePacket) -> None:
        self.total += packet.data["square"]
        packet.data["total"] = self.total


class Collect:
    """A sink that keeps what it saw, in order, and how many packets were alive then."""

    def __init__(self, source: Live | None = None, delay: float = 0.0) -> None:
        self.source = source
        self.delay = delay
        self.rows: list[tuple] = []
        self.most_alive = 0
        self.threads: set[str] = set()
        self.closed = False

    def open(self, context: RunContext) -> None:
        pass

    def write(self, packet: FramePacket) -> None:
        if self.delay:
            time.sleep(self.delay)
        self.rows.append((packet.index, packet.data["square"], packet.data["total"]))
        self.threads.add(threading.current_thread().name)
        if self.source is not None:
            self.most_alive = max(self.most_alive, self.source.alive())

    def close(self) -> None:
        self.closed = True


class FailsAt:
    def __init__(self, frame: int) -> None:
        self.frame = frame

    def process(self, packet: FramePacket) -> None:
        if packet.index == self.frame:
            raise RuntimeError(f"failed on frame {packet.index}")


class WriteFailsAt(Collect):
    def __init__(self, frame: int) -> None:
        super().__init__()
        self.frame = frame

    def write(self, packet: FramePacket) -> None:
        if packet.index == self.frame:
            raise OSError(f"disk full at frame {packet.index}")
        super().write(packet)


def _run(
    n: int, ahead: int, behind: bool, depth: int = 2, slow_sink: bool = False
) -> tuple[Collect, Live, Runner]:
    source = Live(n)
    sink = Collect(source, delay=1e-3 if slow_sink else 0.0)
    runner = Runner(
        RunContext("toy", [], 60.0, n),
        source,
        [Square(), Running()],
        [BackgroundSink(sink, depth) if behind else sink],
        ahead=ahead,
        depth=depth,
    )
    summary = runner.run()
    assert summary.frames == n
    return sink, source, runner


def test_overlapped_runs_give_the_serial_results_in_order():
    serial, _, _ = _run(40, ahead=0, behind=False)
    for ahead, behind in ((1, False), (0, True), (1, True)):
        sink, _, _ = _run(40, ahead, behind)
        assert sink.rows == serial.rows and sink.closed
    assert serial.rows[-1] == (39, 39**2, sum(i * i for i in range(40)))


def test_background_sink_writes_in_its_own_thread():
    sink, _, _ = _run(5, ahead=1, behind=True)
    assert sink.threads == {"sink-writer"}


def test_live_packets_stay_bounded_whatever_the_length():
    """Memory stays flat: the packets alive at once are bounded by the queues, not by the
    run's length, although the sink is slower than the stages (unbounded queues would fill
    with most of the packets)."""
    for n in (20, 200):
        sink, source, runner = _run(n, ahead=1, behind=True, depth=2, slow_sink=True)
        # Prefetch queue (2) + the one the worker holds, the runner's, the writer's queue (2)
        # and the one being written.
        assert runner.prefetch.max_ahead <= 3
        assert sink.most_alive <= 7
        del sink, runner
        assert source.alive() == 0  # nothing kept after the run


def test_prefetch_failure_is_raised_at_its_frame_after_the_frames_before():
    sink = Collect()
    runner = Runner(
        RunContext("toy", [], 60.0, 10),
        (FramePacket(i) for i in range(10)),
        [Square(), FailsAt(4), Running()],
        [BackgroundSink(sink)],
        ahead=2,
    )
    with pytest.raises(RuntimeError, match="frame 4"):
        runner.run()
    assert [r[0] for r in sink.rows] == [0, 1, 2, 3] and sink.closed


def test_background_sink_failure_is_raised_and_the_sink_closed():
    sink = WriteFailsAt(3)
    tables = Collect()
    runner = Runner(
        RunContext("toy", [], 60.0, 50),
        (FramePacket(i) for i in range(50)),
        [Square(), Running()],
        [BackgroundSink(sink), tables],
        ahead=1,
    )
    with pytest.raises(OSError, match="frame 3"):
        runner.run()
    assert [r[0] for r in sink.rows] == [0, 1, 2] and sink.closed and tables.closed
    # The run stopped soon after: at most the queue's packets past the failing one.
    assert 3 <= len(tables.rows) <= 3 + 2 + 2


def test_abandoned_prefetch_stops_and_closes_its_source():
    closed = []

    def source():
        try:
            for i in range(1000):
                yield FramePacket(i)
        finally:
            closed.append(threading.current_thread().name)

    prefetch = Prefetch(source(), [Square()], depth=2)
    assert next(prefetch).index == 0
    prefetch.close()
    assert closed == ["prefetch"]
    with pytest.raises(StopIteration):
        next(prefetch)


def test_track_overlapped_equals_serial_bit_for_bit(tmp_path):
    """`humantrack track` with and without overlap: identical tables and checkpoint contents,
    and the recording has every frame."""
    seq = small_sequence()
    outs = {}
    for overlap in ("true", "false"):
        out = tmp_path / f"overlap-{overlap}"
        args = ["track", str(seq), "--out", str(out), "--seed", "5", *TINY]
        assert main([*args, "--set", f"run.overlap={overlap}"]) == 0
        outs[overlap] = out
    for name in ("joints.csv", "poses.csv", "views.csv", "metrics.csv", "joints.trc"):
        a = (outs["true"] / name).read_bytes()
        assert a == (outs["false"] / name).read_bytes(), name
    for out in outs.values():
        frames = rrd_frames(out / "track.rrd", "/world/estimate/skeleton/markers")
        assert frames == set(range(FRAMES))


def test_kernels_may_not_overlap_under_the_workqueue_layer(monkeypatch):
    import numba

    from humantrack.pipeline import prefetch

    monkeypatch.setattr(numba, "threading_layer", lambda: "workqueue")
    assert not prefetch.kernels_may_overlap()
    monkeypatch.setattr(numba, "threading_layer", lambda: "omp")
    assert prefetch.kernels_may_overlap()

    def not_chosen() -> str:
        raise ValueError("Threading layer is not initialized.")

    monkeypatch.setattr(numba, "threading_layer", not_chosen)
    monkeypatch.setattr(numba.config, "THREADING_LAYER", "workqueue")
    assert not prefetch.kernels_may_overlap()
