"""Errors of the cell_bag package: one root, ``CellBagError``.

Every error about a bag names the file (or folder) it is about: :class:`BagError` carries
``path``, ``reason`` and, where one topic is concerned, ``topic``, and reads
``<path>: [topic <topic>: ]<reason>``.
"""
from __future__ import annotations

from typing import Optional


class CellBagError(Exception):
    """Root of every error raised by cell_bag."""


class ConfigError(CellBagError, ValueError):
    """A bad argument (writer setting, QoS value); the message names it and its value."""


class DefinitionNotFoundError(CellBagError, LookupError):
    """No ``.msg`` file for a message type (or one of its dependencies) was found.

    Attributes:
        type_name: the type that was looked for, e.g. ``fixture_msgs/msg/TrialMarker``.
        searched: the share directories that were searched.
    """

    def __init__(self, type_name: str, searched: list):
        self.type_name = type_name
        self.searched = list(searched)
        super().__init__(f"no .msg definition for {type_name!r}; searched "
                         f"{[str(s) for s in self.searched] or 'nothing'} (set AMENT_PREFIX_PATH "
                         "or pass the package's install prefix)")


class BagError(CellBagError):
    """A bag cannot be written or read.

    Args:
        path: the bag file or rosbag2 folder (the file, where one file of a folder is at fault).
        reason: what is wrong.
        topic: the topic concerned, if any.
    """

    def __init__(self, path, reason: str, topic: Optional[str] = None):
        self.path = str(path)
        self.reason = reason
        self.topic = topic
        where = f"{self.path}: topic {topic}" if topic else self.path
        super().__init__(f"{where}: {reason}")


class TruncatedBagError(BagError):
    """The MCAP file has no summary/footer (recording still running, or killed): recover it."""
