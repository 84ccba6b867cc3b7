"""Offline replay timing (plain library): hand a bag's messages to ``publish`` at the pace they
were recorded, scaled by a rate factor, optionally looping. The ROS side is
:mod:`cell_recorder.player_node`.

Timing is open-loop against the monotonic clock: message *k* is due at
``start + (log_time_k - log_time_0) / rate``; a late message is sent at once and the schedule is
not shifted, so a slow publisher does not stretch the replay.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Dict, Iterator, List, Optional, Sequence

from cell_bag.errors import BagError
from cell_bag.qos import QosSpec
from cell_bag.reader import RawMessage, bag_info, iter_messages

from cell_recorder.errors import ConfigError


@dataclass(frozen=True)
class PlayTopic:
    name: str
    type_name: str
    offered_qos: List[QosSpec]
    message_count: int


@dataclass
class PlayStats:
    published: int = 0
    loops: int = 0
    max_lateness_s: float = 0.0   # how late the worst message went out


def bag_topics(path: str | Path, topics: Optional[Sequence[str]] = None) -> Dict[str, PlayTopic]:
    """The topics of a complete bag to replay (all, or those in ``topics``)."""
    info = bag_info(path)
    if not info.complete:
        raise BagError(path, f"bag is incomplete ({'; '.join(info.problems)}); run 'cell-bag recover' on it first")
    found = {t.name: PlayTopic(t.name, t.type_name, t.offered_qos, t.message_count)
             for t in info.topics}
    if topics:
        missing = [t for t in topics if t not in found]
        if missing:
            raise ConfigError(f"topic filter: {missing} not in {path} (it holds {sorted(found)})")
        found = {t: found[t] for t in topics}
    return found


def play(messages: Callable[[], Iterator[RawMessage]], publish: Callable[[RawMessage], None], *,
         rate: float = 1.0, loop: bool = False, stop: Optional[threading.Event] = None,
         clock: Callable[[], float] = time.monotonic,
         sleep: Callable[[float], None] = time.sleep) -> PlayStats:
    """Replay until the bag ends (or forever with ``loop``, until ``stop`` is set).

    Args:
        messages: returns a fresh iterator over the messages, in log-time order, per pass.
        publish: sends one message.
        rate: speed factor, > 0 (2.0 plays twice as fast).
    """
    if not rate > 0:
        raise ConfigError(f"rate must be > 0, got {rate!r}")
    stop = stop or threading.Event()
    stats = PlayStats()
    while not stop.is_set():
        start = clock()
        t0: Optional[int] = None
        any_msg = False
        for msg in messages():
            if stop.is_set():
                break
            any_msg = True
            if t0 is None:
                t0 = msg.log_time_ns
            due = start + (msg.log_time_ns - t0) / 1e9 / rate
            while True:
                wait = due - clock()
                if wait <= 0 or stop.is_set():
                    break
                sleep(min(wait, 0.1))
            stats.max_lateness_s = max(stats.max_lateness_s, clock() - due)
            publish(msg)
            stats.published += 1
        stats.loops += 1
        if not loop or not any_msg:
            break
    return stats


def bag_messages(path: str | Path, topics: Optional[Sequence[str]] = None
                 ) -> Callable[[], Iterator[RawMessage]]:
    """A factory for :func:`play`: each call re-reads the bag."""
    return lambda: iter_messages(path, topics)
