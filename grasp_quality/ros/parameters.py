"""
The node's parameters: their table (defaults, descriptors), checks and the settings they give.

Parameters marked read-only are set at start (``--ros-args -p name:=value`` or a params
file) and refused afterwards: the recording options, the QoS depth, the query limits
(:class:`~grasp_quality.service.limits.QueryLimits`: a limit any process could lift would bound
nothing), ``lock_parameters`` and ``auth_key_file``.  The others (method, friction, cone
edges, ...) may change at run time unless ``lock_parameters`` is set; the limits hold for
every method.  ``config/grasp_quality.yaml`` documents each one.
"""

import math
import numbers
from typing import Any, Mapping, Optional, Tuple

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.parameter import Parameter

from ..bag import DEFAULT_MAX_QUEUE
from ..core import METHODS
from ..core.contacts import NORMAL_DIRECTIONS
from ..core.defaults import (DEFAULT_CONE_EDGES, DEFAULT_FRICTION, DEFAULT_METHOD,
                             DEFAULT_NORMAL_DIRECTION)
from ..service.limits import LIMIT_NAMES, QueryLimits
from ..service.settings import EvaluationSettings

#: Values of the ``record_compression`` parameter.
RECORD_COMPRESSIONS = ('none', 'zstd', 'lz4')
_LIMITS = QueryLimits()


def _descriptor(description: str, read_only: bool = False,
                floating: Optional[Tuple[float, float]] = None,
                integer: Optional[Tuple[int, int]] = None) -> ParameterDescriptor:
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if floating is not None:
        descriptor.floating_point_range = [
            FloatingPointRange(from_value=floating[0], to_value=floating[1], step=0.0)]
    if integer is not None:
        descriptor.integer_range = [
            IntegerRange(from_value=integer[0], to_value=integer[1], step=0)]
    return descriptor


#: name -> (default, descriptor).  The type of each parameter is that of its default.
PARAMETERS = {
    'friction_coefficient': (DEFAULT_FRICTION, _descriptor(
        'Coulomb friction coefficient of contacts whose cloud has no friction field',
        floating=(0.0, 10.0))),
    'cone_edges': (DEFAULT_CONE_EDGES, _descriptor('Edges of each linearised friction cone',
                                                   integer=(3, 256))),
    'method': (DEFAULT_METHOD, _descriptor(f"Primary method: {' | '.join(METHODS)}")),
    'compute_epsilon': (False, _descriptor(
        'Also compute Ferrari-Canny epsilon (about 30x the cost of p3)')),
    'normal_direction': (DEFAULT_NORMAL_DIRECTION, _descriptor(
        'Whether the cloud normals point out of the object (default) or into it')),
    'torque_origin': ([0.0, 0.0, 0.0], _descriptor(
        'Torque reference point [x, y, z] in the object frame (the centre of mass)')),
    'object_radius': (0.0, _descriptor(
        'Torque scale r in metres; 0 = largest contact distance from the torque origin',
        floating=(0.0, 1.0e6))),
    'uncertainty_samples': (0, _descriptor(
        'Perturbed samples per grasp for p_force_closure and expected_margin (robustness '
        'under contact uncertainty); 0 = off', integer=(0, 100_000))),
    'position_sigma': (0.0, _descriptor(
        'Contact position noise in the tangent plane (object-frame length units)',
        floating=(0.0, 1.0e6))),
    'normal_sigma_deg': (0.0, _descriptor('Contact normal tilt noise, degrees',
                                          floating=(0.0, 180.0))),
    'friction_sigma': (0.0, _descriptor(
        'Log-normal friction noise (standard deviation of the log of the friction scale)',
        floating=(0.0, 10.0))),
    'uncertainty_seed': (0, _descriptor('Seed of the perturbed samples',
                                        integer=(0, 2 ** 63 - 1))),
    'compute_min_friction': (False, _descriptor(
        'Also compute min_friction: the least common friction at which a grasp is force '
        'closure (about 8 LPs a grasp)')),
    # Dynamically typed: an empty default would make it a byte array for good.
    'task_wrench': ([], ParameterDescriptor(
        description='Task wrench [fx, fy, fz, tx, ty, tz] in the object frame (torque about '
        'torque_origin): task_force is the least total normal force that balances it; '
        'empty = off', dynamic_typing=True)),
    'max_points_per_message': (_LIMITS.max_points, _descriptor(
        'Most contacts in one message; a larger query is refused (code TOO_MANY_POINTS)',
        read_only=True, integer=(1, 100_000_000))),
    'max_contacts_per_grasp': (_LIMITS.max_contacts, _descriptor(
        'Most contacts of one grasp; a larger grasp is refused (code TOO_MANY_CONTACTS)',
        read_only=True, integer=(1, 1_000_000))),
    'max_lp_columns': (_LIMITS.max_lp_columns, _descriptor(
        'Most contacts x cone_edges of one grasp (the columns of its linear programs, any '
        'method); a larger grasp is refused (code TOO_MANY_LP_COLUMNS)', read_only=True,
        integer=(3, 100_000_000))),
    'max_hull_points': (_LIMITS.max_hull_points, _descriptor(
        'Most contacts x cone_edges of one grasp evaluated with epsilon (the points of the '
        '6-D convex hull qhull builds where the compiled search cannot certify epsilon); a '
        'larger grasp is refused (code TOO_MANY_HULL_POINTS)',
        read_only=True,
        integer=(3, 100_000_000))),
    'max_reference_seconds': (_LIMITS.max_reference_seconds, _descriptor(
        'Most seconds the reference LPs of the grasps the kernels leave undecided may take in '
        'one query; a grasp left after that is answered as an LP that did not finish',
        read_only=True, floating=(0.0, 3600.0))),
    'max_query_work': (_LIMITS.max_work, _descriptor(
        'Largest estimated work of one query (wrenches x method weight, about 0.1 us each); '
        'a costlier query is refused (code QUERY_TOO_COSTLY)', read_only=True,
        integer=(1, 2 ** 32 - 1))),
    'qos_depth': (10, _descriptor('Keep-last depth of every topic (reliable, volatile)',
                                  read_only=True, integer=(1, 10_000))),
    'lock_parameters': (False, _descriptor(
        'Refuse every parameter change after start (the values given at start stay)',
        read_only=True)),
    'auth_key_file': ('', _descriptor(
        'File holding a shared key: every answer then carries an HMAC-SHA256 of its bytes, '
        'which GraspQualityClient checks when given the same file; empty = off',
        read_only=True)),
    'publish_markers': (True, _descriptor('Publish ~/markers for RViz or Foxglove')),
    'max_marker_grasps': (50, _descriptor('Largest number of grasps drawn on ~/markers',
                                          integer=(0, 10_000))),
    'max_status_grasps': (100, _descriptor(
        'Most grasps given a status of their own on ~/statuses (the first, by grasp id)',
        read_only=True, integer=(0, 100_000))),
    'record_bag': ('', _descriptor(
        'Bag directory to record queries, results, service calls and parameters into '
        '(rosbag2, MCAP); empty = off.  An existing path is kept: <path>_1, _2, ... is used',
        read_only=True)),
    'record_split_bytes': (0, _descriptor(
        'Start the next .mcap file of the bag when the current one reaches this size '
        '(bytes); 0 = never', read_only=True, integer=(0, 2 ** 62))),
    'record_compression': ('none', _descriptor(
        'Chunk compression of the bag: none, zstd or lz4 (rosbag2 reads all three)',
        read_only=True)),
    'record_queue_size': (DEFAULT_MAX_QUEUE, _descriptor(
        'Messages waiting for the bag writer at most; more are dropped and counted',
        read_only=True, integer=(1, 1_000_000))),
}


def settings_from_parameters(values: Mapping[str, Any]) -> EvaluationSettings:
    """
    Compute the evaluation settings from parameter values (missing: their default).

    ``methods`` is ``(method,)``, plus ``'epsilon'`` when ``compute_epsilon`` is set.
    """
    def value(name: str) -> Any:
        return values[name] if name in values else PARAMETERS[name][0]

    method = value('method')
    methods = (method,)
    if value('compute_epsilon') and method != 'epsilon':
        methods += ('epsilon',)
    return EvaluationSettings(
        friction=float(value('friction_coefficient')),
        cone_edges=int(value('cone_edges')), methods=methods,
        normal_direction=value('normal_direction'),
        torque_origin=tuple(float(v) for v in value('torque_origin')),
        object_radius=float(value('object_radius')),
        uncertainty_samples=int(value('uncertainty_samples')),
        position_sigma=float(value('position_sigma')),
        normal_sigma_deg=float(value('normal_sigma_deg')),
        friction_sigma=float(value('friction_sigma')),
        uncertainty_seed=int(value('uncertainty_seed')),
        compute_min_friction=bool(value('compute_min_friction')),
        task_wrench=tuple(float(v) for v in value('task_wrench')),
        limits=QueryLimits(**{field: type(getattr(_LIMITS, field))(value(name))
                              for field, name in LIMIT_NAMES.items()}))


def default_settings() -> EvaluationSettings:
    """Return the settings of a node started with every parameter at its default."""
    return settings_from_parameters({})


def _is_task_wrench(value: Any) -> bool:
    """Tell whether a task_wrench value is empty or 6 finite numbers (any array type)."""
    if value is None or isinstance(value, (str, bytes, bool, int, float)):
        return False
    items = list(value)
    return len(items) in (0, 6) and all(
        isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)
        for v in items)


def validate_parameter(parameter: Parameter) -> str:
    """Say why a value is refused beyond its descriptor's range, or '' when acceptable."""
    value = parameter.value
    if parameter.name == 'method' and value not in METHODS:
        return f"method must be one of {', '.join(METHODS)}, got {value!r}"
    if parameter.name == 'normal_direction' and value not in NORMAL_DIRECTIONS:
        return f"normal_direction must be 'outward' or 'inward', got {value!r}"
    if parameter.name == 'record_compression' and value not in RECORD_COMPRESSIONS:
        return (f"record_compression must be one of {', '.join(RECORD_COMPRESSIONS)}, "
                f'got {value!r}')
    if parameter.name == 'torque_origin':
        if len(value) != 3 or not all(math.isfinite(v) for v in value):
            return f'torque_origin must be 3 finite numbers, got {list(value)!r}'
    if parameter.name == 'task_wrench' and not _is_task_wrench(value):
        return ('task_wrench must be empty (off) or 6 finite numbers [fx, fy, fz, tx, ty, tz], '
                f'got {value!r}')
    return ''


def parameter_to_json(value: Any) -> Any:
    """Turn a parameter value into JSON-ready data (arrays become lists)."""
    if isinstance(value, (str, bytes, bool, int, float)) or value is None:
        return value
    return [parameter_to_json(v) for v in value]


class ParameterError(ValueError):
    """A start-up parameter value the node cannot run with."""
