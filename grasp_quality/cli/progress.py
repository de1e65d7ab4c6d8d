"""
Progress of a long evaluation on stderr, shown only once it is slow.

:class:`ProgressLine` is the one progress line of every command: on a terminal it rewrites
one line in place every :data:`INTERVAL_TTY_S` seconds, and on anything else (a log file, a
pipe) it writes a whole line every :data:`INTERVAL_LOG_S` seconds, so that logs stay
readable; the last count is always written.  :class:`Progress` is the callback
``evaluate_contact_file`` calls with (done, total); it stays silent for the first
:data:`DELAY_S` seconds, so quick commands print nothing extra.  ``label``'s bar
(:class:`grasp_quality.cli.label.LabelProgress`) writes through a line of its own.
"""

from contextlib import contextmanager
import threading
import time
from typing import Iterator, Optional, TextIO

__all__ = ['DELAY_S', 'INTERVAL_TTY_S', 'INTERVAL_LOG_S', 'Progress', 'ProgressLine',
           'notice_when_slow']

#: Seconds a step runs before progress is shown.
DELAY_S = 1.5
#: Seconds between updates of the progress line on a terminal.
INTERVAL_TTY_S = 0.1
#: Seconds between progress lines on a stream that is not a terminal.
INTERVAL_LOG_S = 5.0


class ProgressLine:
    """
    One progress line on ``stream``, written only when it is due.

    Silent for the first ``delay_s`` seconds; then, on a terminal (``stream.isatty()``), the
    line is rewritten in place at most every ``interval_s`` seconds, and on anything else
    (a log file, a pipe) a whole line is written as often.  The last count (done == total)
    is always written once the line has shown.

    Parameters
    ----------
    stream : text stream
        Where to write (stderr in the commands).
    delay_s : float, optional
        Seconds of silence first; none by default.
    interval_s : float, optional
        Seconds between updates; :data:`INTERVAL_TTY_S` on a terminal, else
        :data:`INTERVAL_LOG_S`, by default.

    """

    def __init__(self, stream: TextIO, delay_s: float = 0.0,
                 interval_s: Optional[float] = None) -> None:
        self.stream = stream
        self.tty = bool(getattr(stream, 'isatty', lambda: False)())
        self.delay_s = delay_s
        if interval_s is None:
            interval_s = INTERVAL_TTY_S if self.tty else INTERVAL_LOG_S
        self.interval_s = interval_s
        self.start = time.monotonic()
        self._last: Optional[float] = None
        self._width = 0

    def due(self, done: int, total: int) -> bool:
        """Tell whether the count ``done`` of ``total`` is to be written now."""
        now = time.monotonic()
        if self._last is None and now - self.start < self.delay_s:
            return False
        if self._last is not None and now - self._last < self.interval_s and done < total:
            return False
        self._last = now
        return True

    def write(self, text: str) -> None:
        """Write ``text`` as the line: in place of the last on a terminal, else a new line."""
        if self.tty:
            self.stream.write('\r' + text.ljust(self._width))
            self._width = len(text)
        else:
            self.stream.write(text + '\n')
        self.stream.flush()

    def finish(self) -> None:
        """End the line on a terminal (nothing to do elsewhere)."""
        if self.tty and self._last is not None:
            self.stream.write('\n')
            self.stream.flush()


class Progress:
    """
    Report ``<label>: evaluated <done>/<total> grasps`` on ``stream`` once it is slow.

    Parameters
    ----------
    label : str
        What is evaluated, e.g. the contact file's path.
    stream : text stream
        Where to write (stderr in the commands); a terminal when ``stream.isatty()``.
    delay_s : float, optional
        Seconds of silence first; :data:`DELAY_S` by default.
    interval_s : float, optional
        Seconds between updates (:class:`ProgressLine`'s default by default).

    """

    def __init__(self, label: str, stream: TextIO, delay_s: Optional[float] = None,
                 interval_s: Optional[float] = None) -> None:
        self.label = label
        self._line = ProgressLine(stream, DELAY_S if delay_s is None else delay_s, interval_s)

    def __call__(self, done: int, total: int) -> None:
        """Take the count of grasps evaluated so far; write it if it is time to."""
        if self._line.due(done, total):
            self._line.write(f'{self.label}: evaluated {done}/{total} grasps')

    def finish(self) -> None:
        """End the progress line on a terminal (nothing to do elsewhere)."""
        self._line.finish()


@contextmanager
def notice_when_slow(text: str, stream: TextIO, delay_s: Optional[float] = None
                     ) -> Iterator[None]:
    """
    Write ``text`` as a line on ``stream`` if the block takes longer than ``delay_s``.

    For steps that report no progress of their own, such as parsing a large YAML file.
    """
    def write() -> None:
        stream.write(text + '\n')
        stream.flush()

    timer = threading.Timer(DELAY_S if delay_s is None else delay_s, write)
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
