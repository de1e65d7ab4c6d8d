"""
The node's ROS interface by name: node, namespace, topics, service and recorded types.

The node, its clients, replay and the benchmarks name its endpoints from here.  No ROS
package is imported: the command line's parser reads the default namespace.
"""

#: The node's name; in the default namespace ``/`` its topics are ``/grasp_quality/...``.
NODE_NAME = 'grasp_quality'
DEFAULT_NAMESPACE = '/' + NODE_NAME

#: The node's topics and service, relative to its namespace (``~/<name>`` in the node).
CONTACTS_TOPIC, RESULT_TOPIC, PARAMETERS_TOPIC = 'contacts', 'result', 'parameters'
STATUSES_TOPIC, MARKERS_TOPIC, EVALUATE_SERVICE = 'statuses', 'markers', 'evaluate'

#: The types of what the node records.
CONTACTS_TYPE = RESULT_TYPE = 'sensor_msgs/msg/PointCloud2'
PARAMETERS_TYPE = 'std_msgs/msg/String'
EVALUATE_EVENT_TYPE = 'std_srvs/srv/Trigger_Event'


def interface_name(namespace: str, name: str) -> str:
    """Return ``<namespace>/<name>``, e.g. ``'/grasp_quality/result'`` (slashes normalised)."""
    stripped = namespace.strip('/')
    return f'/{stripped}/{name}' if stripped else f'/{name}'
