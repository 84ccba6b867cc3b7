"""ROS 2 side of ``cell-bag play``: one publisher per recorded topic, serialised bytes out.

Publishers offer the recorded publishers' reliability and durability (a recorded latched
``/fixture/layout`` is replayed latched), keep-last at least 10 deep. Messages are published as
the CDR bytes from the bag (``Publisher.publish(bytes)``), never re-serialised.
"""
from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Dict, Optional, Sequence

from rclpy.duration import Duration
from rclpy.node import Node

from cell_bag.reader import RawMessage

from cell_recorder.player import PlayStats, bag_messages, bag_topics, play
from cell_recorder.ros_types import message_class, publisher_qos


class PlayerNode(Node):
    """Publishes a bag's messages with their original timing."""

    def __init__(self, bag: str | Path, topics: Optional[Sequence[str]] = None, **kwargs):
        super().__init__("bag_player", **kwargs)
        self.bag = Path(bag)
        self.topics = bag_topics(self.bag, topics)
        self.pubs: Dict[str, object] = {}
        for t in self.topics.values():
            self.pubs[t.name] = self.create_publisher(message_class(t.type_name), t.name,
                                                      publisher_qos(t.offered_qos))
        self.stop_event = threading.Event()

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """Wait until every publisher has a subscriber (or the timeout passes)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not self.stop_event.is_set():
            if all(p.get_subscription_count() > 0 for p in self.pubs.values()):
                return True
            time.sleep(0.05)
        return False

    def _publish(self, msg: RawMessage) -> None:
        self.pubs[msg.topic].publish(msg.data)

    def run(self, rate: float = 1.0, loop: bool = False) -> PlayStats:
        """Replay (blocking) in the calling thread."""
        self.get_logger().info(
            f"playing {self.bag} at rate {rate:g}{' (loop)' if loop else ''}: "
            + ", ".join(f"{t.name} [{t.message_count}]" for t in self.topics.values()))
        stats = play(bag_messages(self.bag, list(self.topics)), self._publish, rate=rate,
                     loop=loop, stop=self.stop_event)
        self.linger()
        return stats

    def linger(self, timeout_s: float = 2.0) -> bool:
        """Wait until reliable subscribers acknowledged everything (before the process exits)."""
        ok = True
        for pub in self.pubs.values():
            ok = pub.wait_for_all_acked(Duration(seconds=timeout_s)) and ok
        return ok
