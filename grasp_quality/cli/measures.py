"""The planner-measure flags shared by ``evaluate`` and ``label``, and their one conversion."""

import argparse
from typing import Any, Dict, Tuple

from . import arguments
from ..core import Uncertainty

__all__ = ['add_measure_arguments', 'measures_from_arguments', 'task_wrench_argument']

#: Samples per grasp when a sigma is given without --samples.
DEFAULT_SAMPLES = 100


def task_wrench_argument(text: str) -> Tuple[float, ...]:
    """Read FX,FY,FZ,TX,TY,TZ (or FX,FY,TZ) for --task-wrench."""
    try:
        values = tuple(float(part) for part in text.split(','))
    except ValueError:
        raise argparse.ArgumentTypeError(f'not numbers: {text!r}') from None
    if len(values) not in (3, 6):
        raise argparse.ArgumentTypeError(
            f'6 numbers FX,FY,FZ,TX,TY,TZ (planar: 3, FX,FY,TZ) expected, got {len(values)}')
    return values


def add_measure_arguments(parser: argparse.ArgumentParser, title: str) -> None:
    """
    Declare the planner-measure flags in a group of their own.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    title : str
        The group's title (where the command writes the measures).

    """
    # A group's description is printed as it is (not %-formatted): one '%'.
    measures = parser.add_argument_group(
        title,
        'robustness under contact uncertainty: p_force_closure, its Wilson 95 % interval and '
        'expected_margin over --samples perturbed copies of each grasp (on when --samples or '
        f'a sigma is given; {DEFAULT_SAMPLES} samples by default then)')
    measures.add_argument('--samples', type=int, default=None, metavar='S',
                          help='perturbed samples per grasp (0: off)')
    measures.add_argument('--position-sigma', type=arguments.non_negative_float, default=0.0,
                          metavar='L', help='contact position noise in the tangent plane')
    measures.add_argument('--normal-sigma-deg', type=arguments.non_negative_float,
                          default=0.0, metavar='DEG', help='contact normal tilt noise')
    measures.add_argument('--friction-sigma', type=arguments.non_negative_float, default=0.0,
                          metavar='S', help='log-normal friction noise')
    measures.add_argument('--seed', type=int, default=0, help='seed of the samples (default 0)')
    measures.add_argument('--min-friction', action='store_true',
                          help='the least common friction at which each grasp is force closure')
    measures.add_argument('--task-wrench', type=task_wrench_argument, default=None,
                          metavar='FX,FY,FZ,TX,TY,TZ',
                          help='task wrench (planar: FX,FY,TZ): the least total normal force '
                               'that balances it, task_force')


def measures_from_arguments(args: argparse.Namespace) -> Dict[str, Any]:
    """Return the planner measures the arguments ask for, as evaluate_batch keywords."""
    sigmas = (args.position_sigma, args.normal_sigma_deg, args.friction_sigma)
    samples = args.samples if args.samples is not None else (
        DEFAULT_SAMPLES if any(sigmas) else 0)
    uncertainty = None
    if samples:
        uncertainty = Uncertainty(samples=samples, position_sigma=sigmas[0],
                                  normal_sigma_deg=sigmas[1], friction_sigma=sigmas[2],
                                  seed=args.seed)
    return {'uncertainty': uncertainty, 'min_friction': args.min_friction,
            'task_wrench': args.task_wrench}
