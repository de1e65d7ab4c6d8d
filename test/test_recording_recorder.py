"""Test the background recorder: it never waits for the disk, drops and counts instead."""

import errno
import threading
import time

from bag_samples import DIAG, diagnostics, T0
from grasp_quality.bag import BackgroundRecorder, BagWriter, read_bag
from rclpy.serialization import serialize_message


class _StalledWriter:
    """Accept messages only once released, as a stalled disk would; or fail each write."""

    path = 'stalled'

    def __init__(self, fail=None):
        self.fail = fail
        self.release = threading.Event()
        self.messages, self.closed = [], False
        if fail is not None:
            self.release.set()

    def write(self, topic, data, log_time_ns, publish_time_ns):
        self.release.wait()
        if self.fail is not None:
            raise self.fail
        self.messages.append((topic, data, log_time_ns, publish_time_ns))

    def close(self):
        self.closed = True


def test_background_recorder_drops_and_counts_on_overflow():
    stub, drops, accepted = _StalledWriter(), [], []
    recorder = BackgroundRecorder(stub, max_queue=4, on_drop=lambda t, n: drops.append((t, n)))

    def record_all():
        for i in range(60):
            if recorder.record('/result', b'%d' % i, i):
                accepted.append(i)

    # The writer accepts nothing until released: a record() that waited for it would never
    # return, so the 60 calls finish only if each one queues or drops at once.
    producer = threading.Thread(target=record_all, daemon=True)
    producer.start()
    producer.join(timeout=30)
    assert not producer.is_alive(), 'record() waited for the stalled writer'
    assert stub.messages == []  # everything above happened while the disk stalled
    # The queue holds 4; the writer thread may have taken one more off it.
    assert recorder.dropped == 60 - len(accepted) == len(drops) and 4 <= len(accepted) <= 5
    assert accepted == list(range(len(accepted)))
    assert drops == [('/result', n) for n in range(1, recorder.dropped + 1)]
    assert recorder.state == 'recording'
    stub.release.set()
    assert recorder.close(timeout=5)
    assert stub.closed and [m[2] for m in stub.messages] == accepted
    assert recorder.state == 'closed' and recorder.written == len(accepted)
    assert not recorder.record('/result', b'late', 99) and recorder.dropped == len(drops)


def test_background_recorder_survives_a_write_error():
    stub = _StalledWriter(fail=OSError(errno.ENOSPC, 'No space left on device'))
    drops = []
    recorder = BackgroundRecorder(stub, max_queue=100, on_drop=lambda t, n: drops.append(n))
    assert recorder.record('/result', b'x', 1)
    deadline = time.monotonic() + 5
    while not recorder.state.startswith('error') and time.monotonic() < deadline:
        time.sleep(0.001)
    assert recorder.state.startswith('error: OSError') and 'No space left' in recorder.state
    for i in range(10):
        assert recorder.record('/result', b'x', i) is False  # no exception, counted
    assert recorder.dropped == 11 == len(drops)
    assert recorder.close(timeout=5) is False and stub.closed
    assert recorder.state.startswith('error: ')


def test_background_recorder_with_bag_writer(tmp_path):
    writer = BagWriter(tmp_path / 'bg')
    recorder = BackgroundRecorder(writer, max_queue=10_000)
    recorder.add_topic('/diagnostics', DIAG)
    payloads = [serialize_message(diagnostics(i)) for i in range(200)]
    threads = [threading.Thread(target=lambda k=k: [
        recorder.record('/diagnostics', payloads[i], T0 + i, T0 + i - 1)
        for i in range(k, 200, 4)]) for k in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert recorder.close(timeout=10) and recorder.state == 'closed'
    assert recorder.dropped == 0 and recorder.written == 200 and writer.closed
    messages = list(read_bag(writer.path))
    assert [m.data for m in messages] == payloads
    assert [m.publish_time_ns for m in messages] == [T0 + i - 1 for i in range(200)]


class _ClockedWriter:
    """Note when each message reaches the writer."""

    path = 'clocked'

    def __init__(self):
        self.times, self.messages, self.closed = [], [], False

    def write(self, topic, data, log_time_ns, publish_time_ns):
        self.times.append(time.monotonic())
        self.messages.append(data)

    def close(self):
        self.closed = True


def test_background_recorder_writes_a_batch_after_its_window():
    stub = _ClockedWriter()
    recorder = BackgroundRecorder(stub, batch_window_s=0.05)
    start = time.monotonic()
    for i in range(5):
        assert recorder.record('/result', b'%d' % i, i)
    deadline = time.monotonic() + 5
    while len(stub.messages) < 5 and time.monotonic() < deadline:
        time.sleep(0.001)
    assert stub.messages == [b'%d' % i for i in range(5)]
    # The thread waited the window after the first message, then wrote all five.
    assert stub.times[0] - start >= 0.05
    assert recorder.close(timeout=5) and stub.closed and recorder.written == 5


def test_background_recorder_close_cuts_the_window_short():
    stub = _ClockedWriter()
    recorder = BackgroundRecorder(stub, batch_window_s=1.0)
    assert recorder.record('/result', b'last', 1)
    start = time.monotonic()
    assert recorder.close(timeout=5)
    assert stub.messages == [b'last'] and stub.closed
    assert stub.times[0] - start < 1.0  # written at close, not after the full window
