"""
Schema texts and RIHS01 type hashes of ROS 2 message types, from the installed share dirs.

rosbag2 stores each type's schema as ``ros2msg`` text: the type's ``.msg`` text, then the
text of each dependency (docs/bag-format.md, "Schemas").  The texts and the type
description JSON files that hold the RIHS01 hashes are read from ``share/<pkg>/msg`` and
``share/<pkg>/srv`` of the installed packages.

Service events
--------------
rosidl has no ``.msg`` file for a service event type such as ``std_srvs/srv/Trigger_Event``:
it derives it from the ``.srv`` (``rosidl_parser.definition.Service``)::

    service_msgs/ServiceEventInfo info
    Trigger_Request[<=1] request
    Trigger_Response[<=1] response

:func:`message_definition` writes that text, then its dependencies by the same rules as
for any message, where ``<pkg>/<Srv>_Request`` and ``_Response`` are the two halves of the
``.srv`` file, verbatim.  The result describes exactly the type of the
``share/<pkg>/srv/<Srv>.json`` type description (same RIHS01 hash, checked by the tests)
and decodes with ROS 2 ``.msg`` parsers.  rosbag2 0.26 (Jazzy) instead stores
``SRV: <pkg>/srv/<Srv>`` followed by the raw ``.srv`` text, which ``.msg`` parsers such as
mcap-ros2-support, Foxglove or Lichtblick cannot read (ros2/rosbag2#2365); rosbag2 itself
never reads schema texts when it plays a bag back.
"""

import functools
import importlib.util
import json
import os
import re
import sys
from typing import List, Optional, Tuple

__all__ = ['message_definition', 'share_dir', 'type_description_hash']

_SEPARATOR = '=' * 80
_MAX_DEPTH = 50  # rosbag2's ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH
_FULL_TYPE = re.compile(r'^([A-Za-z][A-Za-z0-9_]*)/(msg|srv)/([A-Za-z][A-Za-z0-9_]*)$')
# rosbag2's MSG_FIELD_TYPE_REGEX: the first word of each line of a .msg text.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset(('bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
                         'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
_SRV_PARTS = ('_Request', '_Response')
_EVENT = '_Event'


@functools.lru_cache(maxsize=None)
def share_dir(package: str) -> str:
    """
    Find the ``share/<package>`` directory of an installed ROS package.

    ``ament_index_python`` first (it needs ``AMENT_PREFIX_PATH``), then the ament resource
    index of this interpreter's prefix (a virtual environment with ROS from PyPI), then the
    prefix of the package's Python module (``<prefix>/lib/pythonX.Y/site-packages``).

    Parameters
    ----------
    package : str
        ROS package name, e.g. ``'sensor_msgs'``.

    Returns
    -------
    str
        The absolute path of its ``share`` directory.

    Raises
    ------
    LookupError
        If the package is not installed.

    """
    try:
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory(package)
    except (ImportError, LookupError, OSError, ValueError):
        pass
    prefixes = [sys.prefix, sys.base_prefix]
    try:
        spec = importlib.util.find_spec(package)
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.origin:
        prefixes.append(os.path.abspath(os.path.join(os.path.dirname(spec.origin),
                                                     *([os.pardir] * 4))))
    for prefix in prefixes:
        marker = os.path.join(prefix, 'share', 'ament_index', 'resource_index', 'packages',
                              package)
        if os.path.isfile(marker):
            return os.path.join(prefix, 'share', package)
    raise LookupError(f'ROS package {package!r} not found (AMENT_PREFIX_PATH, {sys.prefix})')


def _read_text(path: str) -> str:
    with open(path, 'r', encoding='utf-8', newline='') as stream:
        return stream.read()


def _split_srv(text: str) -> Tuple[str, str]:
    """Split a ``.srv`` text at its ``---`` line into the request and the response texts."""
    offset = 0
    for line in text.splitlines(keepends=True):
        if line.rstrip('\r\n') == '---':
            return text[:offset], text[offset + len(line):]
        offset += len(line)
    raise ValueError('a .srv file needs a --- line between request and response')


def _split_type(type_name: str) -> Tuple[str, Optional[str], str]:
    """Split ``pkg/Type`` or ``pkg/msg/Type`` into (package, namespace or None, name)."""
    parts = type_name.split('/')
    if len(parts) == 2 and all(parts):
        return parts[0], None, parts[1]
    if len(parts) == 3 and all(parts):
        return parts[0], parts[1], parts[2]
    raise ValueError(f'cannot understand the type name {type_name!r}')


@functools.lru_cache(maxsize=None)
def _definition_text(type_name: str) -> str:
    """
    Return the text of one type, without its dependencies.

    ``pkg/msg/Type`` and ``pkg/Type`` come from ``share/pkg/msg/Type.msg``;
    ``pkg/[srv/]Srv_Request`` and ``_Response`` are the halves of ``share/pkg/srv/Srv.srv``;
    ``pkg/[srv/]Srv_Event`` is the event message rosidl derives from that service.
    """
    package, namespace, name = _split_type(type_name)
    share = share_dir(package)
    if namespace in (None, 'msg'):
        path = os.path.join(share, 'msg', name + '.msg')
        if os.path.isfile(path):
            return _read_text(path)
    if namespace in (None, 'srv'):
        if name.endswith(_EVENT):
            service = name[:-len(_EVENT)]
            if os.path.isfile(os.path.join(share, 'srv', service + '.srv')):
                return (f'service_msgs/ServiceEventInfo info\n'
                        f'{service}_Request[<=1] request\n'
                        f'{service}_Response[<=1] response\n')
        for index, suffix in enumerate(_SRV_PARTS):
            if name.endswith(suffix):
                path = os.path.join(share, 'srv', name[:-len(suffix)] + '.srv')
                if os.path.isfile(path):
                    return _split_srv(_read_text(path))[index]
    raise LookupError(f'no message definition for {type_name!r} in {share}')


def _dependencies(text: str, package: str) -> List[str]:
    """List the non-primitive field types of a ``.msg`` text, as written, sorted."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        found.add(name if '/' in name else package + '/' + name)
    return sorted(found)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """
    Build the ``ros2msg`` schema text of a message type, as rosbag2 stores it in MCAP.

    The type's own text comes first, verbatim; then each dependency not written yet, depth
    first and in alphabetical order at each level: a newline, a line of 80 ``=``, a line
    ``MSG: <dep>``, then the dependency's text, where ``<dep>`` is the type as the field
    writes it (``std_msgs/Header``; a bare name gets the package of the text it is in).
    The ``.msg`` files are found in the ``share/<pkg>/msg`` directories of the installed
    packages.  A service event type (``<pkg>/srv/<Srv>_Event``) gets the text rosidl derives
    from the ``.srv`` (module documentation).

    Parameters
    ----------
    type_name : str
        Full type name: ``'sensor_msgs/msg/PointCloud2'``, ``'std_srvs/srv/Trigger_Event'``
        (also ``..._Request`` and ``..._Response``).

    Returns
    -------
    str
        The complete message definition.

    Raises
    ------
    ValueError
        If ``type_name`` is not of the form ``pkg/msg/Type`` or ``pkg/srv/Type``.
    LookupError
        If the type or one of its dependencies has no definition installed.

    """
    match = _FULL_TYPE.match(type_name)
    if match is None:
        raise ValueError(f'type names look like pkg/msg/Type or pkg/srv/Type_Event, '
                         f'not {type_name!r}')
    seen = set()

    def append(text: str, package: str, depth: int) -> str:
        if depth > _MAX_DEPTH:
            raise ValueError(f'dependencies of {type_name!r} nest deeper than {_MAX_DEPTH}')
        out = [text]
        for dependency in _dependencies(text, package):
            if dependency in seen:
                continue
            seen.add(dependency)
            out.append('\n' + _SEPARATOR + '\nMSG: ' + dependency + '\n')
            out.append(append(_definition_text(dependency), dependency.split('/')[0],
                              depth + 1))
        return ''.join(out)

    return append(_definition_text(type_name), match.group(1), 1)


@functools.lru_cache(maxsize=None)
def type_description_hash(type_name: str) -> str:
    """
    Look up the RIHS01 type hash of a message type in its type description JSON file.

    Parameters
    ----------
    type_name : str
        Full type name, e.g. ``'sensor_msgs/msg/PointCloud2'`` (read from
        ``share/sensor_msgs/msg/PointCloud2.json``) or ``'std_srvs/srv/Trigger_Event'``
        (from ``share/std_srvs/srv/Trigger.json``).

    Returns
    -------
    str
        ``'RIHS01_<hex>'``, or ``''`` when no hash is installed for the type.

    """
    match = _FULL_TYPE.match(type_name)
    if match is None:
        return ''
    package, namespace, name = match.groups()
    if namespace == 'srv':
        for suffix in _SRV_PARTS + (_EVENT,):
            if name.endswith(suffix):
                name = name[:-len(suffix)]
                break
    try:
        path = os.path.join(share_dir(package), namespace, name + '.json')
        with open(path, 'r', encoding='utf-8') as stream:
            document = json.load(stream)
    except (LookupError, OSError, ValueError):
        return ''
    for entry in document.get('type_hashes', ()):
        if entry.get('type_name') == type_name:
            return str(entry.get('hash_string', ''))
    return ''
