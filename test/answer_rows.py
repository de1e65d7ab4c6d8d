"""Compare answer rows byte for byte, padding included, apart from their timing."""

import numpy as np


def untimed_bytes(rows: np.ndarray) -> bytes:
    """Return the rows' bytes with ``eval_time_us`` zeroed, the padding as it was."""
    # tobytes copies the buffer whole; a structured copy (rows.copy()) goes field by field
    # into new memory and leaves the padding whatever the heap held.
    copied = np.frombuffer(bytearray(rows.tobytes()), rows.dtype)
    copied['eval_time_us'] = 0.0
    return copied.tobytes()
