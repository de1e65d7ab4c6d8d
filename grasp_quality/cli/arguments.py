"""
Argument types shared by the commands: each turns a string into a checked value.

A type raises :class:`argparse.ArgumentTypeError` with a message that says what was
expected, so argparse prints ``argument --x: <message>`` and the command exits with 2.
"""

import argparse
import math
from typing import Tuple

from ..core import resolve_methods

__all__ = ['methods', 'friction', 'cone_edges', 'positive_seconds', 'positive_int',
           'positive_float', 'non_negative_float']


def methods(text: str) -> Tuple[str, ...]:
    """Parse ``p3``, ``p3,exact`` or ``all`` into method names (the first is primary)."""
    try:
        return resolve_methods(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def friction(text: str) -> float:
    """Parse a friction coefficient: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a number, got {text!r}') from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f'must be a finite number >= 0, got {text!r}')
    return value


def cone_edges(text: str) -> int:
    """Parse the edges of a linearised friction cone: an integer >= 3."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected an integer, got {text!r}') from None
    if value < 3:
        raise argparse.ArgumentTypeError(f'must be at least 3, got {value}')
    return value


def positive_seconds(text: str) -> float:
    """Parse a duration: a finite number of seconds > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected a number of seconds, got {text!r}'
                                         ) from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text!r}')
    return value


def positive_int(text: str) -> int:
    """Parse an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected an integer, got {text!r}') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'must be at least 1, got {value}')
    return value


def positive_float(text: str) -> float:
    """Parse a finite number > 0."""
    value = _number(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f'must be a finite number > 0, got {text}')
    return value


def non_negative_float(text: str) -> float:
    """Parse a finite number >= 0."""
    value = _number(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f'must be a finite number >= 0, got {text}')
    return value


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'not a number: {text!r}') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'must be a finite number, got {text}')
    return value
