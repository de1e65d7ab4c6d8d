"""
The query service: a query's contacts in, its answer out, within limits, step by step.

Everything the node does with a query that needs no ROS: the settings it is evaluated with
(:mod:`.settings`), its contacts as arrays (:mod:`.contact_cloud`) grouped into grasps
(:mod:`.grouping`), the limits of what it may cost (:mod:`.limits`), its evaluation in steps
(:mod:`.evaluation`), the queue of queries (:mod:`.query_queue`), its outcome
(:mod:`.outcome`), its answer as rows (:mod:`.answer`) and the node's counters
(:mod:`.counters`).  It takes arrays and returns values: reading and writing message bytes is
:mod:`grasp_quality.ros`'s, which imports this layer and never the reverse.
"""
