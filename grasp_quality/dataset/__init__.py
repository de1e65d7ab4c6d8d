"""
Label grasp datasets at scale: Parquet contacts in, Parquet labels out, on Dask.

:func:`label` labels a Parquet file or directory of contacts on an embedded LocalCluster
(every core of this machine) or an existing Dask cluster; :func:`label_table` labels an
in-memory table in this process; :func:`cluster_map` maps any callable over items on the
same backend.  Imports only :mod:`grasp_quality.core` and :mod:`grasp_quality.files` of this
package.
"""

from .cluster import cluster_map, dask_client, machine_cores
from .labelling import DEFAULT_PARTITION_GRASPS, label, LabelSummary
from .labels import contacts_to_labels, label_table, LabelOptions
from .schema import DatasetError

__all__ = ['cluster_map', 'contacts_to_labels', 'dask_client', 'DatasetError',
           'DEFAULT_PARTITION_GRASPS', 'label', 'label_table', 'LabelOptions', 'LabelSummary',
           'machine_cores']
