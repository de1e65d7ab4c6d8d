"""A function run on a thread of its own, its result or error kept for the thread that asked."""

import threading
import traceback
from typing import Any, Callable, Optional

__all__ = ['Background']


class Background:
    """
    Run ``function`` on a daemon thread; ``done()`` is called (on that thread) when it ends.

    The node writes a large query's ``~/evaluate`` JSON this way, so that its executor goes
    on with other callbacks; ``done`` triggers the guard condition that brings the answer
    back to the executor thread.

    Attributes
    ----------
    result : object
        What ``function`` returned (None until it finished, or when it raised).
    error : str or None
        The traceback when ``function`` raised.

    """

    def __init__(self, function: Callable[[], Any], done: Callable[[], None]) -> None:
        self.result: Any = None
        self.error: Optional[str] = None

        def run() -> None:
            try:
                self.result = function()
            except Exception:  # noqa: B902 - reported on the thread that asked
                self.error = traceback.format_exc()
            finally:
                done()

        self.thread = threading.Thread(target=run, name='grasp_quality background',
                                       daemon=True)
        self.thread.start()

    @property
    def finished(self) -> bool:
        """Tell whether ``function`` has ended."""
        return not self.thread.is_alive()
