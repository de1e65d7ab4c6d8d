"""
Re-evaluate recorded bags, or play them into a live node, and compare the answers.

One module per concept: :mod:`.recorded` (a bag's queries paired with their results, and
what cannot be read), :mod:`.compare` (a recorded result against a fresh one; the report),
:mod:`.offline` (``grasp-quality replay BAG``: evaluate again in this process), :mod:`.live`
(``--publish``: play the queries into a running node), :mod:`.fleet` (several bags, one
Dask task each, a table of them), :mod:`.regression_bag` (record the committed regression
bag).

``grasp-quality replay`` exits with 0 when every result matches, 1 on any mismatch (a
value that differs, a message that cannot be read, a query without a result, a result
without a query, a truncated bag, a foreign type on the node's topics; also when no node
answers ``--publish``), 2 when nothing of the bag can be read, and 3 when the bag holds no
grasp_quality query to compare (the report then names the topics it found).
"""

from .compare import (check_rtol, compare_answers, DEFAULT_RTOL, Mismatch, ReplayReport,
                      values_close)
from .fleet import BagReplay, find_bags, FleetReport, replay_bags
from .live import DEFAULT_TIMEOUT_S, NodeNotAnsweringError, replay_bag_publish
from .offline import replay_bag, settings_for_result
from .recorded import load_bag, read_result, UnreadableBagError

__all__ = ['BagReplay', 'DEFAULT_RTOL', 'DEFAULT_TIMEOUT_S', 'FleetReport', 'Mismatch',
           'NodeNotAnsweringError', 'ReplayReport', 'UnreadableBagError', 'check_rtol',
           'compare_answers', 'find_bags', 'load_bag', 'read_result', 'replay_bag',
           'replay_bag_publish', 'replay_bags', 'settings_for_result', 'values_close']
