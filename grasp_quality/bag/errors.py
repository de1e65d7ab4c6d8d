"""The errors of the bag storage layer."""

__all__ = ['BagError', 'BagInUseError', 'BagNotClosedError']


class BagError(RuntimeError):
    """Raised for a bag that cannot be written, read or recovered as asked."""


class BagNotClosedError(BagError):
    """Raised when reading a bag whose ``.mcap`` file was never closed (see ``recover``)."""


class BagInUseError(BagError):
    """Raised by ``recover`` for a file that a running process is still writing."""
