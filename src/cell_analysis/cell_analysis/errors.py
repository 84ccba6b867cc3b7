"""The package's error and warning types.

Everything this package raises on bad input derives from :class:`CellAnalysisError`;
problems that only cost one trial (a truncated trial, a data gap) are reported as
:class:`CellAnalysisWarning` and collected in the report instead of stopping the analysis.
"""
from __future__ import annotations

from cell_bag.errors import BagError as _BagFileError


class CellAnalysisError(Exception):
    """Root of all errors raised by ``cell_analysis``."""


class BagError(CellAnalysisError, _BagFileError):
    """A bag cannot be read or lacks what the analysis needs.

    Also a :class:`cell_bag.errors.BagError` (the bag reader's errors come through as this one).

    Args:
        path: the bag file or rosbag2 folder.
        reason: what is wrong.
        topic: the topic concerned, if any.
    """


class PeaksFileError(CellAnalysisError):
    """A typed-in peaks file is malformed.

    Args:
        path: the YAML file.
        field: dotted path of the offending field (``objects.shaver.operations.dis-1.F``).
        value: the offending value (``None`` where the field is missing).
        reason: what is wrong.
    """

    def __init__(self, path: str, field: str, value: object, reason: str):
        self.path = str(path)
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{self.path}: field '{field}': value {value!r}: {reason}")


class CellAnalysisWarning(UserWarning):
    """Something was skipped or worked around; the analysis went on."""
