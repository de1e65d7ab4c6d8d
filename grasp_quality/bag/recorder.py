"""
Write messages off the caller's thread: :class:`BackgroundRecorder`.

The caller (a ROS callback) must never wait for the disk, so :meth:`BackgroundRecorder.record`
puts the message in a bounded queue and returns; a thread of its own writes the queue to a
:class:`~grasp_quality.bag.writer.BagWriter`.  When the queue is full, or after the writer
failed, messages are dropped and counted instead.

The thread wakes once per batch, not once per message: after the first message of a batch it
waits ``batch_window_s`` (20 ms by default), then writes everything queued by then.
"""

import logging
import os
import queue
import threading
from typing import Any, Callable, Optional

__all__ = ['BackgroundRecorder', 'DEFAULT_BATCH_WINDOW_S', 'DEFAULT_MAX_QUEUE']

log = logging.getLogger(__name__)

#: Messages :class:`BackgroundRecorder` holds before it starts dropping.
DEFAULT_MAX_QUEUE = 1000

#: Seconds the writer thread waits after a batch's first message before writing the batch.
#: One wake-up per message, each taking the GIL from the evaluating thread for its write, cost
#: an evaluating thread 8-10 % of its rate, one per 20 ms 3-5 % (the node: ``recording_cost``
#: in bench, 5-9 % against 1-4 %).
DEFAULT_BATCH_WINDOW_S = 0.02

_STOP = object()


class BackgroundRecorder:
    """
    Write messages to a :class:`BagWriter` on a thread of its own, behind a bounded queue.

    Parameters
    ----------
    writer : BagWriter
        The writer (anything with ``write(topic, data, log_time_ns, publish_time_ns)`` and
        ``close()``); the recorder owns it and closes it in :meth:`close`.
    max_queue : int, optional
        Messages waiting at most (default :data:`DEFAULT_MAX_QUEUE`).
    on_drop : callable, optional
        Called as ``on_drop(topic, dropped_total)`` for each dropped message, on the thread
        that dropped it; exceptions it raises are logged and ignored.
    batch_window_s : float, optional
        Seconds the writer thread waits after a batch's first message before it writes the
        batch (default :data:`DEFAULT_BATCH_WINDOW_S`; 0 writes each message at once).  A
        message reaches the writer at most this much later; :meth:`close` cuts the wait short.

    Notes
    -----
    :meth:`record` never waits: when the queue is full, or after the writer failed (disk
    full, ...), it drops the message, counts it in :attr:`dropped` and calls ``on_drop``.
    Messages leave the queue one at a time as they are written, so ``max_queue`` bounds what
    the recorder holds, plus the one message being written.
    :attr:`state` is ``'recording'``, ``'closed'`` or ``'error: <reason>'``.

    """

    def __init__(self, writer: Any, max_queue: int = DEFAULT_MAX_QUEUE,
                 on_drop: Optional[Callable[[str, int], Any]] = None,
                 batch_window_s: float = DEFAULT_BATCH_WINDOW_S) -> None:
        if int(max_queue) <= 0:
            raise ValueError(f'max_queue must be > 0, got {max_queue}')
        if not 0 <= float(batch_window_s) <= 1:
            raise ValueError(f'batch_window_s must be in [0, 1], got {batch_window_s}')
        self._batch_window_s = float(batch_window_s)
        self._wake = threading.Event()
        self._writer = writer
        self._queue: 'queue.Queue[Any]' = queue.Queue(int(max_queue))
        self._on_drop = on_drop
        self._drop_lock = threading.Lock()
        self._dropped = 0
        self._written = 0
        self._error: Optional[str] = None
        self._closing = False
        self._closed = False
        name = os.path.basename(str(getattr(writer, 'path', 'bag')))
        self._thread = threading.Thread(target=self._run, name=f'bag-writer-{name}',
                                        daemon=True)
        self._thread.start()

    @property
    def writer(self) -> Any:
        """Return the writer that messages go to."""
        return self._writer

    @property
    def dropped(self) -> int:
        """Messages dropped so far (queue full, writer failed, or recorder closed)."""
        return self._dropped

    @property
    def written(self) -> int:
        """Messages the writer has accepted so far."""
        return self._written

    @property
    def pending(self) -> int:
        """Messages waiting in the queue (approximate)."""
        return self._queue.qsize()

    @property
    def state(self) -> str:
        """Report ``'recording'``, ``'closed'`` or ``'error: <reason>'`` (diagnostics)."""
        if self._error is not None:
            return 'error: ' + self._error
        return 'closed' if self._closed else 'recording'

    def add_topic(self, name: str, type_name: str, qos: Any = None) -> None:
        """Declare a topic on the writer (synchronously, before recording its messages)."""
        self._writer.add_topic(name, type_name, qos)

    def record(self, topic: str, data: bytes, log_time_ns: int,
               publish_time_ns: Optional[int] = None) -> bool:
        """
        Queue one message for writing; never blocks.

        Parameters
        ----------
        topic : str
            A topic declared on the writer.
        data : bytes
            The CDR bytes.
        log_time_ns : int
            Receive time (ns).
        publish_time_ns : int, optional
            Send time (ns); defaults to ``log_time_ns``.

        Returns
        -------
        bool
            True if queued, False if dropped.

        """
        if self._error is None and not self._closing:
            try:
                self._queue.put_nowait((topic, data, log_time_ns, publish_time_ns))
                return True
            except queue.Full:
                pass
        self._drop(topic)
        return False

    def _drop(self, topic: str) -> None:
        with self._drop_lock:
            self._dropped += 1
            total = self._dropped
        if self._on_drop is not None:
            try:
                self._on_drop(topic, total)
            except Exception:  # noqa: B902 - a callback must not break recording
                log.exception('on_drop callback failed')

    def _run(self) -> None:
        item = None
        while item is not _STOP:
            item = self._queue.get()
            if item is not _STOP and self._batch_window_s:
                self._wake.wait(self._batch_window_s)
            while item is not _STOP:
                self._write(item)
                try:
                    item = self._queue.get_nowait()
                except queue.Empty:
                    break
        try:
            self._writer.close()
        except Exception as error:  # noqa: B902 - reported through state
            self._error = self._error or f'{type(error).__name__}: {error}'
            log.error('closing the bag failed: %s', error)
        self._closed = True

    def _write(self, item: Any) -> None:
        if self._error is not None:
            self._drop(item[0])
            return
        try:
            self._writer.write(*item)
            self._written += 1
        except Exception as error:  # noqa: B902 - reported through state and drops
            self._error = f'{type(error).__name__}: {error}'
            log.error('recording failed, dropping further messages: %s', self._error)
            self._drop(item[0])

    def close(self, timeout: Optional[float] = 10.0) -> bool:
        """
        Write what is queued, then close the writer and stop the thread.

        Parameters
        ----------
        timeout : float, optional
            Longest wait (s) for the queue to drain and the writer to close; None waits as
            long as it takes.

        Returns
        -------
        bool
            True if the queue drained and the writer closed without error.  False after an
            error (see :attr:`state`) or if the time ran out; in that case the writer thread
            goes on and closes the writer when it has written the rest.

        """
        if not self._closing:
            self._closing = True  # from now on record() drops
            self._wake.set()  # write the last batch now
            try:
                self._queue.put(_STOP, timeout=timeout)
            except queue.Full:
                log.warning('bag writer did not drain within %s s (%d pending)', timeout,
                            self.pending)
                return False
        self._thread.join(timeout)
        if self._thread.is_alive():
            log.warning('bag writer did not finish within %s s (%d pending)', timeout,
                        self.pending)
            return False
        return self._error is None

    def __enter__(self) -> 'BackgroundRecorder':
        return self

    def __exit__(self, *exc_info: Any) -> None:
        self.close()
