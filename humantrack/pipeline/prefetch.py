"""Overlapping the runner's work: frames prepared ahead, and sinks that write behind.

Two wrappers let the :class:`~humantrack.pipeline.runner.Runner` run parts of a frame's work
at the same time as others, each in one worker thread with a bounded queue, so that memory
stays flat whatever the sequence's length:

* :class:`Prefetch` takes the source and the stages that do not depend on earlier frames'
  results (decoding and silhouettes: they read nothing but the frame and the fixed
  backgrounds) and runs them for the next frames while the caller tracks the current one.
  It must stop before any stage that reads what the tracker found on the previous frame (the
  person region), so those run in frame order exactly as without the overlap.
* :class:`BackgroundSink` hands finished packets to a sink (the Rerun recording) in a worker
  thread, so that encoding images and logging do not hold up the next frame. It suits sinks
  that read only the packet: a sink that reads live state after each frame (the run folder's
  checkpoint reads the tracker's) must stay in the caller's thread.

Packets move through the queues in frame order and every packet reaches the consumer, so the
results are those of the serial order (the same computations on the same inputs). A failure in
a worker is raised in the caller's thread at the frame it happened at, after the frames before
it have gone through; a :class:`BackgroundSink` writes every packet it was given before it
closes the sink.

Threads help only where the work releases Python's global interpreter lock: OpenCV, large
NumPy operations and Numba kernels compiled with ``nogil=True`` (the tracker's likelihood
kernels). docs/performance.md measures what the overlap gives on 2 cores.
"""

from __future__ import annotations

import importlib
import queue
import threading
import time
from collections.abc import Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

import numba

if TYPE_CHECKING:
    from humantrack.pipeline.runner import FramePacket, RunContext

__all__ = ["Prefetch", "BackgroundSink", "DEFAULT_DEPTH", "kernels_may_overlap"]

#: Packets a queue holds (a worker may hold one more while it computes it).
DEFAULT_DEPTH = 2

_END = object()


class _Failure:
    """An exception raised in a worker, carried through the queue to the caller."""

    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


def _put(q: queue.Queue, item: object, stop: threading.Event) -> bool:
    """Put ``item`` unless ``stop`` is set first; returns whether it was put."""
    while not stop.is_set():
        try:
            q.put(item, timeout=0.05)
            return True
        except queue.Full:
            continue
    return False


class Prefetch:
    """Packets of ``source`` after ``stages``, computed ahead in a worker thread.

    Iterating yields the packets in the source's order, each processed by every stage in
    order, at most ``depth`` packets ahead of the consumer (plus the one the worker is
    computing). A stage or source failure is raised by the iteration at the packet it failed
    on. Call :meth:`close` when done (the runner does, also after a failure): it stops the
    worker after its current packet and closes the source in the worker's thread.

    Parameters
    ----------
    source : iterable of FramePacket
    stages : sequence of Stage
        Stages that depend on nothing but their packet and fixed inputs.
    depth : int
        Queue size, >= 1.

    Attributes
    ----------
    max_ahead : int
        The most packets that were computed and not yet taken by the consumer at one time
        (bounded by ``depth + 1``).
    """

    def __init__(
        self,
        source: Iterable[FramePacket],
        stages: Sequence[Any] = (),
        depth: int = DEFAULT_DEPTH,
    ) -> None:
        if depth < 1:
            raise ValueError(f"depth: expected >= 1, got {depth}")
        self.source = source
        self.stages = list(stages)
        self.depth = int(depth)
        self.max_ahead = 0
        self._queue: queue.Queue = queue.Queue(maxsize=self.depth)
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._made = 0
        self._taken = 0
        self._seconds = {"source": 0.0} | {type(s).__name__: 0.0 for s in self.stages}
        self._thread: threading.Thread | None = None
        self._finished = False

    def _work(self) -> None:
        packets = iter(self.source)
        try:
            while not self._stop.is_set():
                t0 = time.perf_counter()
                packet = next(packets, None)
                self._seconds["source"] += time.perf_counter() - t0
                if packet is None:
                    break
                for stage in self.stages:
                    t0 = time.perf_counter()
                    stage.process(packet)
                    self._seconds[type(stage).__name__] += time.perf_counter() - t0
                with self._lock:
                    self._made += 1
                    self.max_ahead = max(self.max_ahead, self._made - self._taken)
                if not _put(self._queue, packet, self._stop):
                    return
                del packet
            _put(self._queue, _END, self._stop)
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
            _put(self._queue, _Failure(exc), self._stop)
        finally:
            close = getattr(packets, "close", None)
            if close is not None:
                close()

    def __iter__(self) -> Iterator[FramePacket]:
        return self

    def __next__(self) -> FramePacket:
        if self._finished:
            raise StopIteration
        if self._thread is None:
            self._thread = threading.Thread(target=self._work, name="prefetch", daemon=True)
            self._thread.start()
        item = self._queue.get()
        if item is _END:
            self._finished = True
            raise StopIteration
        if isinstance(item, _Failure):
            self._finished = True
            raise item.exc
        with self._lock:
            self._taken += 1
        return item

    def close(self) -> None:
        """Stop the worker (after the packet it is computing) and wait for it."""
        self._stop.set()
        self._finished = True
        thread, self._thread = self._thread, None
        if thread is None:
            return
        while thread.is_alive():
            try:  # unblock a worker waiting to put
                while True:
                    self._queue.get_nowait()
            except queue.Empty:
                pass
            thread.join(timeout=0.05)

    def worker_seconds(self) -> dict[str, float]:
        """Wall time in the worker: ``"source"`` and each stage by class name (seconds)."""
        return dict(self._seconds)


class BackgroundSink:
    """A sink that writes its packets in a worker thread, through a bounded queue.

    :meth:`open` opens the wrapped sink in the caller's thread; :meth:`write` queues the
    packet (waiting while ``depth`` packets are queued) and returns; :meth:`close` waits until
    every queued packet is written, then closes the wrapped sink. A failure of the wrapped
    sink's ``write`` is raised by the next :meth:`write` or by :meth:`close`; the packets after
    it are not written.

    The packets handed over must not change afterwards (the runner hands each packet to its
    sinks after its last stage and then drops it).

    Parameters
    ----------
    sink : Sink
        A sink that reads only the packets (not state that moves on with the run).
    depth : int
        Queue size, >= 1.

    Attributes
    ----------
    timing_key : str
        The runner's name for the time the caller spends here (``"wait:sink:<class>"``:
        waiting for room in the queue, and at :meth:`close` for the queue to drain).
    """

    def __init__(self, sink: Any, depth: int = DEFAULT_DEPTH) -> None:
        if depth < 1:
            raise ValueError(f"depth: expected >= 1, got {depth}")
        self.sink = sink
        self.depth = int(depth)
        name = type(sink).__name__
        self._key = f"sink:{name}"
        self.timing_key = f"wait:sink:{name}"
        self._queue: queue.Queue = queue.Queue(maxsize=self.depth)
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._failed = threading.Event()
        self._thread: threading.Thread | None = None
        self._seconds = {self._key: 0.0, self.timing_key: 0.0}

    def open(self, context: RunContext) -> None:
        """Open the wrapped sink and start the worker."""
        self.sink.open(context)
        self._thread = threading.Thread(target=self._work, name="sink-writer", daemon=True)
        self._thread.start()

    def _work(self) -> None:
        while True:
            packet = self._queue.get()
            if packet is _END:
                return
            if self._failed.is_set():
                continue  # drop what follows a failure, keep draining
            t0 = time.perf_counter()
            try:
                self.sink.write(packet)
            except BaseException as exc:  # noqa: BLE001 - raised in the caller's thread
                self._error = exc
                # Stays set after the error is raised in the caller's thread, so that the
                # packets queued behind the failed one are still dropped.
                self._failed.set()
            self._seconds[self._key] += time.perf_counter() - t0
            del packet

    def _raise(self) -> None:
        if self._error is not None:
            exc, self._error = self._error, None
            raise exc

    def write(self, packet: FramePacket) -> None:
        """Queue one finished packet for the wrapped sink."""
        if self._thread is None:
            raise RuntimeError("BackgroundSink.write before open")
        self._raise()
        self._queue.put(packet)

    def close(self) -> None:
        """Write every queued packet, close the wrapped sink; raise a write's failure."""
        t0 = time.perf_counter()
        try:
            if self._thread is not None:
                self._queue.put(_END)
                self._thread.join()
                self._thread = None
        finally:
            self._seconds[self.timing_key] += time.perf_counter() - t0
            try:
                self.sink.close()
            finally:
                self._raise()

    def worker_seconds(self) -> dict[str, float]:
        """Wall time of the wrapped sink's writes in the worker (``"sink:<class>"``) and the
        caller's wait at :meth:`close` (``"wait:sink:<class>"``), seconds."""
        return dict(self._seconds)


def kernels_may_overlap() -> bool:
    """Whether Numba's parallel kernels may run in two threads at once.

    Numba's ``omp`` and ``tbb`` threading layers accept parallel kernels launched from several
    threads; its ``workqueue`` layer does not (it stops the process). Returns False when the
    layer in use, or the one Numba would choose (``NUMBA_THREADING_LAYER``, then ``tbb``,
    ``omp``, ``workqueue``), is ``workqueue``.
    """
    try:
        return numba.threading_layer() != "workqueue"
    except ValueError:  # not chosen yet: the first parallel kernel will choose it
        pass
    wanted = str(numba.config.THREADING_LAYER).lower()
    layers = {"tbb": ["tbb"], "omp": ["omp"], "safe": ["tbb"], "forksafe": ["tbb"]}
    for name in layers.get(wanted, [] if wanted == "workqueue" else ["tbb", "omp"]):
        try:
            importlib.import_module(f"numba.np.ufunc.{name}pool")
        except (ImportError, OSError):
            continue
        return True
    return False
