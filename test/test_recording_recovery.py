"""Test bag recovery: after a SIGKILL, of a truncated file, and when the recovery fails."""

import errno
import os
from pathlib import Path
import signal
import subprocess
import sys
import textwrap
import time

from bag_samples import (decoded_messages, DIAG, digest, has_no_footer_or_fails, PC2,
                         point_cloud, REPO_ROOT, T0, unclose, write_sample_bag)
from grasp_quality.bag import bag_info, BagError, BagNotClosedError, BagWriter, read_bag, recover
from mcap.reader import make_reader
import mcap.writer
import pytest
from rclpy.serialization import serialize_message
import yaml


@pytest.fixture
def recorded(tmp_path):
    """Write a small bag: PointCloud2, DiagnosticArray and Trigger_Event messages."""
    return write_sample_bag(tmp_path / 'bag')


CHILD = textwrap.dedent("""\
    import os, sys, time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.serialization import serialize_message
    from grasp_quality.bag import BagWriter
    writer = BagWriter(sys.argv[1])
    writer.add_topic('/stream', 'diagnostic_msgs/msg/DiagnosticArray')
    side = os.open(sys.argv[2], os.O_WRONLY | os.O_CREAT | os.O_APPEND)
    os.write(side, ('path ' + writer.path + '\\n').encode())
    index = 0
    while True:
        msg = DiagnosticArray()
        msg.header.stamp.sec = index
        msg.status = [DiagnosticStatus(name='s%d' % k, message='x' * 40) for k in range(4)]
        now = time.time_ns()
        writer.write('/stream', serialize_message(msg), now, now)
        os.write(side, ('%d %d\\n' % (index, time.time_ns())).encode())  # after write()
        index += 1
        time.sleep(0.002)
    """)


def _written(side):
    """Read the child's side file: message index -> time written (ns), complete lines."""
    if not side.exists():
        return {}
    lines = side.read_text().split('\n')[1:-1]
    return dict(tuple(map(int, line.split())) for line in lines)


def test_sigkill_durability_and_recovery(tmp_path):
    script, side = tmp_path / 'child.py', tmp_path / 'side.txt'
    script.write_text(CHILD)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO_ROOT)] + [p for p in [os.environ.get('PYTHONPATH')] if p]))
    child = subprocess.Popen([sys.executable, str(script), str(tmp_path / 'live'), str(side)],
                             env=env)
    try:
        # Kill once the child has been writing for 1.5 s by its own clock: the messages of
        # its first half second are then well past the flush interval.
        deadline = time.monotonic() + 60
        while True:
            assert child.poll() is None, 'the writer process died'
            assert time.monotonic() < deadline, 'the writer process did not write for 1.5 s'
            times = list(_written(side).values())
            if len(times) >= 20 and times[-1] - times[0] >= 1_500_000_000:
                break
            time.sleep(0.01)  # polling the side file
        killed_at = time.time_ns()
        child.send_signal(signal.SIGKILL)
    finally:
        child.kill()
        child.wait()
    path = side.read_text().split('\n')[0].split(' ', 1)[1]
    written = _written(side)
    mcap_file = os.path.join(path, 'live_0.mcap')
    assert has_no_footer_or_fails(mcap_file)
    assert not os.path.exists(os.path.join(path, 'metadata.yaml'))
    with pytest.raises(BagNotClosedError):
        next(read_bag(path))
    info = bag_info(path)
    assert not info.closed and not info.files[0].closed and info.message_count > 0

    report = recover(path)
    assert not report.already_closed and report.metadata_written
    assert report.files[0].rewritten and not report.files[0].was_closed
    kept = report.files[0].messages_kept
    assert sorted(os.listdir(path)) == ['live_0.mcap', 'metadata.yaml']  # nothing left aside

    with open(mcap_file, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary.statistics.message_count == kept
    indices = [msg.header.stamp.sec for _, _, msg in decoded_messages(mcap_file)]
    assert indices == list(range(kept))  # a prefix of the stream, nothing out of order
    must_survive = [i for i, at in written.items() if at < killed_at - 1_000_000_000]
    assert must_survive and max(must_survive) < kept
    lost = [at for i, at in written.items() if i >= kept]
    window_s = (killed_at - min(lost)) / 1e9 if lost else 0.0
    print(f'SIGKILL: {len(written)} written, {kept} recovered, {len(lost)} lost, '
          f'oldest lost message written {window_s:.3f} s before the kill')
    with open(os.path.join(path, 'metadata.yaml')) as stream:
        metadata = yaml.safe_load(stream)['rosbag2_bagfile_information']
    assert metadata['message_count'] == kept and metadata['files'][0]['message_count'] == kept
    assert [m.topic for m in read_bag(path)] == ['/stream'] * kept

    before = digest(path)
    again = recover(path)
    assert again.already_closed and again.message_count == kept
    assert digest(path) == before


def test_recover_leaves_a_closed_bag_alone(recorded):
    path, _ = recorded
    before = digest(path)
    mtimes = {p: os.stat(os.path.join(path, p)).st_mtime_ns for p in os.listdir(path)}
    report = recover(path)
    assert report.already_closed and not report.metadata_written
    assert report.message_count == 14 and 'nothing changed' in report.to_text()
    assert digest(path) == before
    assert {p: os.stat(os.path.join(path, p)).st_mtime_ns for p in os.listdir(path)} == mtimes


def test_recover_truncated_file_and_interrupted_recovery(tmp_path):
    with BagWriter(tmp_path / 'cut', chunk_size=20_000) as writer:
        writer.add_topic('/cloud', PC2)
        writer.add_topic('/idle', DIAG)  # declared, never written: kept by recover()
        for i in range(30):
            writer.write('/cloud', serialize_message(point_cloud(i)), T0 + i)
    path, mcap_file = writer.path, writer.files[0]
    os.remove(os.path.join(path, 'metadata.yaml'))
    data = Path(mcap_file).read_bytes()
    # An interrupted earlier recovery: the original set aside, a partial new file.
    Path(mcap_file + '.orig').write_bytes(data[:len(data) // 2 + 100])
    Path(mcap_file).write_bytes(b'garbage')
    report = recover(path)
    kept = report.files[0].messages_kept
    assert report.files[0].rewritten and 0 < kept < 30 and 'truncated' in report.files[0].note
    assert sorted(os.listdir(path)) == ['cut_0.mcap', 'metadata.yaml']
    messages = list(read_bag(path))
    assert [m.log_time_ns for m in messages] == [T0 + i for i in range(kept)]
    info = bag_info(path)
    assert info.closed and info.message_count == kept
    assert {t.name: t.message_count for t in info.topics} == {'/cloud': kept, '/idle': 0}


RECOVER_WITH_LIMIT = textwrap.dedent("""\
    import resource, sys
    limit = int(sys.argv[2])
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    from grasp_quality.bag import BagError, recover
    try:
        recover(sys.argv[1])
    except BagError as error:
        print(error)
        sys.exit(3)
    """)


def _killed_bag(directory, **writer_options):
    """Write 30 point clouds, then leave the bag as a killed writer would."""
    with BagWriter(directory, chunk_size=20_000, **writer_options) as writer:
        writer.add_topic('/cloud', PC2)
        writer.add_topic('/diagnostics', DIAG)
        for i in range(30):
            writer.write('/cloud', serialize_message(point_cloud(i)), T0 + i)
    unclose(writer.path)
    return writer.path


def test_recovery_that_hits_a_file_size_limit_leaves_the_bag_as_it_was(tmp_path):
    # A real write failure from the kernel: the recovering process may not write files
    # larger than a third of the bag (RLIMIT_FSIZE; Python ignores SIGXFSZ, so the write
    # fails with EFBIG), as a disk that fills up during the rewrite would.
    path = _killed_bag(tmp_path / 'full')
    before, info = digest(path), bag_info(path).to_dict()
    assert not info['closed'] and info['message_count'] > 10
    size = sum(f['size_bytes'] for f in info['files'])
    script = tmp_path / 'recover_with_limit.py'
    script.write_text(RECOVER_WITH_LIMIT)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(REPO_ROOT)] + [p for p in [os.environ.get('PYTHONPATH')] if p]))
    done = subprocess.run([sys.executable, str(script), path, str(size // 3)], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 3, done.stdout + done.stderr
    assert os.strerror(errno.EFBIG) in done.stdout and 'full_0.mcap' in done.stdout
    assert 'the bag is unchanged' in done.stdout
    assert digest(path) == before  # same names, same bytes, still no metadata.yaml
    assert sorted(os.listdir(path)) == ['full_0.mcap']
    assert bag_info(path).to_dict() == info
    report = recover(path)  # without the limit the same bag recovers
    assert report.files[0].messages_kept == info['message_count']
    assert bag_info(path).closed


def test_recovery_that_fails_in_a_later_file_leaves_every_file_as_it_was(
        tmp_path, monkeypatch):
    # A split bag whose writer was killed: every file lacks its end.  The disk fills up
    # while the second file is rewritten, after the first one was rewritten completely.
    path = _killed_bag(tmp_path / 'split', split_bytes=100_000)
    before, info = digest(path), bag_info(path).to_dict()
    names = sorted(before)
    assert len(names) >= 3 and not any(f['closed'] for f in info['files'])
    first = info['files'][0]['message_count']
    calls = []
    add_message = mcap.writer.Writer.add_message

    def add_message_until_full(self, *args, **kwargs):
        calls.append(1)
        if len(calls) > first + 1:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return add_message(self, *args, **kwargs)

    monkeypatch.setattr(mcap.writer.Writer, 'add_message', add_message_until_full)
    with pytest.raises(BagError) as failure:
        recover(path)
    assert isinstance(failure.value.__cause__, OSError)
    assert failure.value.__cause__.errno == errno.ENOSPC
    text = str(failure.value)
    assert 'split_1.mcap' in text and os.strerror(errno.ENOSPC) in text
    assert 'the bag is unchanged' in text
    assert digest(path) == before and sorted(os.listdir(path)) == names
    assert bag_info(path).to_dict() == info
    monkeypatch.undo()
    report = recover(path)
    assert [f.messages_kept for f in report.files] == [
        f['message_count'] for f in info['files']]
    assert sorted(os.listdir(path)) == sorted(names + ['metadata.yaml'])


def test_recovery_that_cannot_write_metadata_keeps_an_interrupted_recovery_as_it_was(
        tmp_path):
    # An earlier recovery was interrupted with the original set aside as .orig; this one
    # rewrites it completely, then cannot create metadata.yaml's temporary file.
    path = _killed_bag(tmp_path / 'cut')
    mcap_file = os.path.join(path, 'cut_0.mcap')
    os.replace(mcap_file, mcap_file + '.orig')
    Path(mcap_file).write_bytes(b'garbage')
    os.mkdir(os.path.join(path, 'metadata.yaml.tmp'))
    before = digest(path)
    with pytest.raises(BagError, match='writing metadata.yaml failed') as failure:
        recover(path)
    assert 'the bag is unchanged' in str(failure.value)
    assert digest(path) == before
    assert sorted(os.listdir(path)) == ['cut_0.mcap', 'cut_0.mcap.orig', 'metadata.yaml.tmp']
    os.rmdir(os.path.join(path, 'metadata.yaml.tmp'))
    report = recover(path)
    assert report.files[0].rewritten and report.files[0].messages_kept > 10
    assert sorted(os.listdir(path)) == ['cut_0.mcap', 'metadata.yaml']
