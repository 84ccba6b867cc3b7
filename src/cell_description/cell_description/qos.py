"""QoS profiles of the cell, chosen once (STYLE.md rule 6). The only module here that imports rclpy.

- :data:`LATCHED`: reliable + transient-local, depth 1: latched state that a node started later
  must still get (the layout, faults, stage status, the twin's support state).
- :func:`latched`: the same with a deeper history (a subscriber that must not miss a status).
- :data:`PER_STAGE`: latched with a history that keeps one message per stage (64 stages).
- :func:`reliable`: reliable, volatile, keep-last ``depth``: commands, states and streams that are
  recorded (no sample may be lost while the subscriber keeps up).
- :func:`best_effort`: best-effort, volatile: a stream where only the newest sample matters.

Example:
    >>> from cell_description.qos import LATCHED, reliable
    >>> LATCHED.depth, reliable(100).depth
    (1, 100)
"""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def latched(depth: int = 1) -> QoSProfile:
    """Reliable + transient-local, keep-last ``depth``."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def reliable(depth: int = 10) -> QoSProfile:
    """Reliable, volatile, keep-last ``depth``."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def best_effort(depth: int = 10) -> QoSProfile:
    """Best-effort, volatile, keep-last ``depth``."""
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)


#: Latched state, depth 1.
LATCHED = latched(1)
#: Latched per-stage results (the payload estimates): deep enough to keep every stage of a
#: product, so a node started later gets them all.
PER_STAGE = latched(64)
