"""files/atomic: a file appears complete or not at all."""

from grasp_quality.files.atomic import write_atomically
import pytest


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / 'labels.json'
    target.write_bytes(b'old')

    def fail_halfway(stream):
        stream.write(b'new, but not all of it')
        raise RuntimeError('disk full')

    with pytest.raises(RuntimeError, match='disk full'):
        write_atomically(target, fail_halfway)
    assert target.read_bytes() == b'old'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['labels.json']


def test_a_write_replaces_the_file_whole(tmp_path):
    target = tmp_path / 'labels.json'
    target.write_bytes(b'old')
    write_atomically(target, lambda stream: stream.write(b'new'))
    assert target.read_bytes() == b'new'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['labels.json']
