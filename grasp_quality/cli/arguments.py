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
    return non_negative_float(text)


def cone_edges(text: str) -> int:
    """Parse the edges of a linearised friction cone: an integer >= 3."""
    return _integer(text, 3)


def positive_seconds(text: str) -> float:
    """Parse a duration: a finite number of seconds > 0."""
    return _bounded(_float(text, 'a number of seconds'), text, '>', 0.0)


def positive_int(text: str) -> int:
    """Parse an integer >= 1."""
    return _integer(text, 1)


def positive_float(text: str) -> float:
    """Parse a finite number > 0."""
    return _bounded(_float(text), text, '>', 0.0)


def non_negative_float(text: str) -> float:
    """Parse a finite number >= 0."""
    return _bounded(_float(text), text, '>=', 0.0)


def _float(text: str, what: str = 'a number') -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected {what}, got {text!r}') from None


def _bounded(value: float, text: str, relation: str, bound: float) -> float:
    inside = value > bound if relation == '>' else value >= bound
    if not (math.isfinite(value) and inside):
        raise argparse.ArgumentTypeError(
            f'must be a finite number {relation} {bound:g}, got {text!r}')
    return value


def _integer(text: str, least: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected an integer, got {text!r}') from None
    if value < least:
        raise argparse.ArgumentTypeError(f'must be at least {least}, got {value}')
    return value
