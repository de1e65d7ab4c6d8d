"""
grasp_quality: fast, correct force-closure tests and grasp qualities for ROS 2.

The names exported here come from :mod:`grasp_quality.core` and import no ROS module;
the node, client and recorder live in their own modules.
"""

from .core import (BatchEvaluator, BatchResult, evaluate, evaluate_batch, GraspResult,
                   InvalidGraspError, METHODS, Uncertainty)

__all__ = ['BatchEvaluator', 'BatchResult', 'evaluate', 'evaluate_batch', 'GraspResult',
           'InvalidGraspError', 'METHODS', 'Uncertainty']
