"""The ``grasp-quality`` command line: one module per command."""

from .commands import main

__all__ = ['main']
