"""
The numerical core of grasp_quality: numpy and scipy only, no ROS, no files.

Implements the central-axis force-closure tests of Bounab, Sidobre and Zaatri (Alg. 1,
Q_P3; Alg. 2, Q_P4) and the baselines they compare against: the exact LP test, Liu's ray
shooting and Ferrari-Canny epsilon.
"""

from .contacts import Grasp, InvalidGraspError, make_grasp
from .evaluate import evaluate, evaluate_batch
from .evaluator import BatchEvaluator
from .methods import resolve_methods
from .reference import evaluate_grasp
from .results import BatchResult, GraspResult, MethodOutcome, METHODS
from .uncertainty import Uncertainty
from .wrenches import primitive_wrenches, WrenchSet

__all__ = [
    'BatchEvaluator', 'BatchResult', 'evaluate', 'evaluate_batch', 'evaluate_grasp', 'Grasp',
    'GraspResult', 'InvalidGraspError', 'make_grasp', 'METHODS', 'MethodOutcome',
    'primitive_wrenches', 'resolve_methods', 'Uncertainty', 'WrenchSet',
]
