"""cell-ctl: operator commands for a running cell, from a terminal.

    cell-ctl stage N [--object NAME] [--wait-s 10]   request a stage; wait for the sequencer's answer
                                                   (no --object: whatever product the cell runs)
    cell-ctl fixture-setup [--wait-s 60]           arm the fixture, apply the latched layout, take the
                                                   empty-fixture baseline, grip

It publishes what `ros2 topic pub --once /cell/stage fixture_msgs/msg/StageRequest
"{object: screwdriver, stage: N}"` would on a real Jazzy install, stamped, and waits for the
sequencer's answer on /cell/stage_status (accepted or rejected, carrying that stamp), publishing
the request again every second until the answer comes. Exit 0: accepted; 1: rejected (the reason
is printed) or no answer within --wait-s. `fixture-setup` is the operator's step before the first
stage (what the demo does): wait for the planner's /fixture/layout and a fault-free fixture, call
fixture/arm, apply the layout (fixture/apply_layout), take the empty-fixture baseline the
sequencer weighs each stage against (cell/record_baseline: the product is not on yet; without
a sequencer a warning, and the stages go unweighed), grip (fixture/grip); exit 1 naming the step
that failed.
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading


def _stage_of(obj: str, stage: int) -> str:
    return f"stage {stage} of {obj!r}" if obj else f"stage {stage}"


def publish_stage(obj: str, stage: int, wait_s: float, stop: threading.Event | None = None) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from .stage_request import StageRejected, StageRequester

    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)   # main() handles the signals
    node = rclpy.create_node("cell_ctl")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        requester = StageRequester(node)
        try:
            requester.request(obj, stage, timeout_s=wait_s, stop=stop)
        except StageRejected as exc:
            print(f"cell-ctl: {_stage_of(obj, stage)} rejected: {exc}", file=sys.stderr)
            return 1
        except TimeoutError as exc:
            print(f"cell-ctl: {exc}", file=sys.stderr)
            return 1
        print(f"cell-ctl: {_stage_of(obj, stage)} accepted; progress on /cell/stage_status")
        return 0
    finally:
        # the spinning thread must have left rclpy before anything is destroyed, or the process
        # ends in "terminate called without an active exception"
        executor.shutdown(timeout_sec=5.0)
        spinner.join(5.0)
        node.destroy_node()
        rclpy.try_shutdown()


def fixture_setup(wait_s: float) -> int:
    from .demo import CellClient

    client = CellClient()
    try:
        client.wait_for(lambda: client.layout is not None, wait_s, "the planner's /fixture/layout")
        client.fixture_ready(wait_s)
        client.arm_fixture()
        applied = client.apply_layout(timeout_s=wait_s)
        try:   # no sequencer yet: the fixture is still set up, the stages just go unweighed
            print(f"cell-ctl: {client.record_baseline(timeout_s=min(wait_s, 10.0))}")
        except (TimeoutError, RuntimeError) as exc:
            print(f"cell-ctl: no empty-fixture baseline ({exc}): the stages will not be weighed",
                  file=sys.stderr)
        gripped = client.grip_all()
        print(f"cell-ctl: fixture armed, modules at {[round(h, 4) for h in applied.heights]} m, "
              f"holding {list(gripped.holding)}")
        return 0
    except (TimeoutError, RuntimeError) as exc:
        print(f"cell-ctl: fixture set-up failed: {exc}", file=sys.stderr)
        return 1
    finally:
        client.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cell-ctl", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    stage = sub.add_parser("stage", help="trigger one disassembly stage")
    stage.add_argument("stage", type=int, help="0-based stage index")
    stage.add_argument("--object", default="",
                       help="the product: its name or its folder; the sequencer refuses a stage of "
                            "another product (default: none named, the product the cell runs)")
    stage.add_argument("--wait-s", type=float, default=10.0,
                       help="how long to wait for the sequencer's answer [s]")
    setup = sub.add_parser("fixture-setup", help="arm the fixture, apply the latched layout, grip")
    setup.add_argument("--wait-s", type=float, default=60.0, help="bound of each step [s]")
    args = parser.parse_args(argv)
    if args.command == "fixture-setup":
        try:
            return fixture_setup(args.wait_s)
        except KeyboardInterrupt:
            print("cell-ctl: interrupted during the fixture set-up", file=sys.stderr)
            return STOPPED_EXIT
    if args.stage < 0:
        parser.error(f"stage must be >= 0, got {args.stage}")
    if not args.wait_s > 0:
        parser.error(f"--wait-s must be > 0, got {args.wait_s}")
    # one way to stop: SIGINT and SIGTERM only set a flag that the wait looks at, so neither can
    # cut rclpy's set-up or tear-down short; exit 130, no traceback
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        code = publish_stage(args.object, args.stage, args.wait_s, stop)
    except KeyboardInterrupt:
        code = STOPPED_EXIT
    if stop.is_set():
        print("cell-ctl: interrupted before the sequencer answered", file=sys.stderr)
        return STOPPED_EXIT
    return code


#: exit code after SIGINT or SIGTERM (the shell's 128 + SIGINT)
STOPPED_EXIT = 130


if __name__ == "__main__":
    sys.exit(main())
