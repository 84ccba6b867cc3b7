"""``cell-bag``: inspect, recover and replay the cell's bags.

    cell-bag info BAG [--json]
    cell-bag recover BAG [-o OUTPUT] [--json]
    cell-bag play BAG [--rate R] [--loop] [--topics T [T ...]] [--delay S] [--wait-subscribers S]

BAG is a rosbag2 directory (``metadata.yaml`` + MCAP) or an ``.mcap`` file. Exit status: 0 ok,
1 the bag is incomplete (``info``) or nothing could be salvaged (``recover``), 2 bad usage or
an unreadable bag.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from datetime import datetime, timezone
from typing import List, Optional

from cell_bag.errors import CellBagError
from cell_bag.reader import BagInfo, bag_info

from cell_recorder.errors import CellRecorderError


def _fmt_time(ns: Optional[int]) -> str:
    if ns is None:
        return "-"
    return datetime.fromtimestamp(ns / 1e9, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f UTC")


def format_info(info: BagInfo) -> str:
    """The human-readable text of ``cell-bag info``."""
    lines = [
        f"Bag:          {info.path}",
        f"Files:        {', '.join(str(f.name) for f in info.files)} ({info.size_bytes / 1024:.1f} KiB)",
        f"Storage:      mcap, profile {info.profile or '?'}, library {info.library or '?'}",
        f"Complete:     {'yes' if info.complete else 'NO'}"
        + ("" if info.has_metadata_yaml or info.path.is_file() else " (no metadata.yaml)"),
        f"Duration:     {info.duration_s:.3f} s",
        f"Start:        {_fmt_time(info.start_ns)}",
        f"End:          {_fmt_time(info.end_ns)}",
        f"Messages:     {info.message_count}",
        "Topics:",
    ]
    width = max([len(t.name) for t in info.topics] + [5])
    for t in info.topics:
        q = t.offered_qos[0] if t.offered_qos else None
        qos = f"{q.reliability}/{q.durability}/{q.history}({q.depth})" if q else "no QoS"
        lines.append(f"  {t.name:<{width}}  {t.type_name:<36} {t.message_count:>9}  {qos}")
    for p in info.problems:
        lines.append(f"Problem:      {p}")
    return "\n".join(lines)


def _cmd_info(args) -> int:
    info = bag_info(args.bag)
    print(json.dumps(info.as_dict(), indent=2) if args.json else format_info(info))
    return 0 if info.complete else 1


def _cmd_recover(args) -> int:
    from cell_bag.recover import recover_bag
    result = recover_bag(args.bag, args.output)
    if args.json:
        print(json.dumps(result.as_dict(), indent=2))
    else:
        state = "was already complete" if result.was_complete else f"was incomplete ({result.reason})"
        print(f"{result.source} {state}")
        print(f"recovered {result.messages} messages from {result.chunks_salvaged} chunks "
              f"({result.chunks_damaged} damaged) into {result.output}")
        if result.backup:
            print(f"original kept as {result.backup}")
        for name, n in sorted(result.topics.items()):
            print(f"  {name}: {n}")
    return 0 if result.messages or result.was_complete else 1


def _cmd_play(args) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from cell_recorder.player_node import PlayerNode

    rclpy.init(args=args.ros_args)
    node = None
    try:
        node = PlayerNode(args.bag, args.topics)
        if args.wait_subscribers > 0 and not node.wait_for_subscribers(args.wait_subscribers):
            node.get_logger().warning(f"not every topic has a subscriber after "
                                      f"{args.wait_subscribers:g} s; playing anyway")
        if args.delay > 0:
            time.sleep(args.delay)
        stats = node.run(rate=args.rate, loop=args.loop)
        print(f"PLAY_DONE published={stats.published} loops={stats.loops} "
              f"max_lateness_s={stats.max_lateness_s:.4f}", flush=True)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="cell-bag", description="Inspect, recover and replay cell bags.")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("info", help="topics, types, counts, duration")
    p.add_argument("bag")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_info)
    p = sub.add_parser("recover", help="salvage a truncated bag into a valid one")
    p.add_argument("bag")
    p.add_argument("-o", "--output", help="write here instead of in place")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_recover)
    p = sub.add_parser("play", help="republish with the original timing")
    p.add_argument("bag")
    p.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1)")
    p.add_argument("--loop", action="store_true", help="start over at the end")
    p.add_argument("--topics", nargs="+", help="only these topics")
    p.add_argument("--delay", type=float, default=0.0, help="wait before playing, s")
    p.add_argument("--wait-subscribers", type=float, default=0.0, metavar="S",
                   help="wait up to S s for a subscriber on every topic")
    p.set_defaults(func=_cmd_play)
    return ap


def main(argv: Optional[List[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: List[str] = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    args = build_parser().parse_args(argv)
    args.ros_args = ["cell-bag"] + ros_args
    try:
        return args.func(args)
    except (CellRecorderError, CellBagError) as exc:
        print(f"cell-bag: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
