"""Errors of the cell_recorder package: one root, ``CellRecorderError``.

The bag itself (writing, reading, recovering) raises cell_bag's errors
(``cell_bag.errors.CellBagError`` and below); the recorder's own are about its parameters.
"""
from __future__ import annotations


class CellRecorderError(Exception):
    """Root of every error raised by cell_recorder."""


class ConfigError(CellRecorderError, ValueError):
    """A parameter or command-line value is bad; the message names it and its value."""
