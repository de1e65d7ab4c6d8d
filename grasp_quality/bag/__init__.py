"""
rosbag2 bags in MCAP storage: write, record in the background, read, describe, recover.

A bag is a directory as ROS 2 Jazzy's rosbag2 writes it (docs/bag-format.md)::

    <dir>/metadata.yaml          version 9, written by close() or by recover()
    <dir>/<name>_0.mcap          name = basename of <dir>; _1, _2, ... when split

One module per concept: :mod:`.schemas` (schema texts, RIHS01 type hashes),
:mod:`.metadata` (metadata.yaml, ``offered_qos_profiles``), :mod:`.writer`
(:class:`BagWriter`), :mod:`.recorder` (:class:`BackgroundRecorder`), :mod:`.reader`
(:func:`read_bag`, :func:`bag_info`), :mod:`.recovery` (:func:`recover`), :mod:`.errors`.
This package stores messages; it knows nothing of what they mean.
"""

from .errors import BagError, BagInUseError, BagNotClosedError
from .format import DEFAULT_CHUNK_SIZE
from .metadata import METADATA_FILE, offered_qos_profiles, ROS_DISTRO
from .reader import bag_info, BagInfo, BagMessage, FileInfo, read_bag, TopicInfo
from .recorder import BackgroundRecorder, DEFAULT_MAX_QUEUE
from .recovery import FileRecovery, recover, RecoveryReport
from .schemas import message_definition, type_description_hash
from .writer import BagWriter, DEFAULT_FLUSH_INTERVAL_S

__all__ = ['BackgroundRecorder', 'BagError', 'BagInUseError', 'BagInfo', 'BagMessage',
           'BagNotClosedError', 'BagWriter', 'FileInfo', 'FileRecovery', 'RecoveryReport',
           'TopicInfo', 'bag_info', 'message_definition', 'offered_qos_profiles', 'read_bag',
           'recover', 'type_description_hash', 'DEFAULT_CHUNK_SIZE',
           'DEFAULT_FLUSH_INTERVAL_S', 'DEFAULT_MAX_QUEUE', 'METADATA_FILE', 'ROS_DISTRO']
