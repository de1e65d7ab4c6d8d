"""
The defaults every entry point shares.

The functions of the core, contact files, the node's parameters, ``label`` and the command
line take these when the caller gives nothing.
"""

__all__ = ['DEFAULT_METHOD', 'DEFAULT_FRICTION', 'DEFAULT_CONE_EDGES', 'DEFAULT_NORMAL_DIRECTION']

#: The primary method.
DEFAULT_METHOD = 'p3'
#: The friction coefficient of contacts that give none.
DEFAULT_FRICTION = 0.5
#: Edges of each linearised friction cone.
DEFAULT_CONE_EDGES = 12
#: How contact normals point: out of the object.
DEFAULT_NORMAL_DIRECTION = 'outward'
