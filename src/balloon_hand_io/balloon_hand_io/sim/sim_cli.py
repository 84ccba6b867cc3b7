"""``balloon-hand-sim``: run the simulated fixture devices as their own process, or inject faults
into a running one over the bus.

    balloon-hand-sim [run] [--config FILE] [--interface udp_multicast] [--channel 239.74.163.2[:PORT]]
    balloon-hand-sim inject drive-fault HAND [--code 0x2310] [--persistent]
    balloon-hand-sim inject clear-drive-fault HAND | block HAND on|off | heartbeat NODE on|off
    balloon-hand-sim inject leak HAND RATE_PA_S | seal HAND on|off|auto | valve-open HAND on|off
    balloon-hand-sim inject power-cycle HAND | bus-gone [--for-s S] | bus-restore

udp_multicast must stay on this machine: the command refuses to run while network interfaces
other than loopback are visible (run it under tools/isolated), unless --allow-lan is given.
"""
from __future__ import annotations

import argparse
import logging
import signal
import socket
import sys
import threading

from ..config import INTERFACES, BusConfig, load_config
from ..errors import BalloonHandIoError, ConfigError
from .control_client import DEFAULT_CONTROL_NODE_ID, SimControlClient
from .virtual_fixture import VirtualFixture


def _bus_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default=None, help="parameter file (default: the package's)")
    parser.add_argument("--interface", default="udp_multicast", choices=[i for i in INTERFACES if i != "socketcan"])
    parser.add_argument("--channel", default="", help="udp_multicast group[:port] (default 239.74.163.2)")
    parser.add_argument("--control-node-id", type=int, default=DEFAULT_CONTROL_NODE_ID)
    parser.add_argument("--allow-lan", action="store_true",
                        help="allow udp_multicast with non-loopback interfaces present")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="balloon-hand-sim", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command")
    run = sub.add_parser("run", help="run the simulated devices (default)")
    _bus_args(run)
    run.add_argument("--log-level", default="WARNING")
    inject = sub.add_parser("inject", help="inject a fault into a running simulator over the bus")
    _bus_args(inject)
    what = inject.add_subparsers(dest="what", required=True)
    p = what.add_parser("drive-fault"); p.add_argument("hand", type=int)
    p.add_argument("--code", type=lambda s: int(s, 0), default=0x2310); p.add_argument("--persistent", action="store_true")
    p = what.add_parser("clear-drive-fault"); p.add_argument("hand", type=int)
    p = what.add_parser("block"); p.add_argument("hand", type=int); p.add_argument("state", choices=["on", "off"])
    p = what.add_parser("heartbeat"); p.add_argument("node", type=int); p.add_argument("state", choices=["on", "off"])
    p = what.add_parser("leak"); p.add_argument("hand", type=int); p.add_argument("rate_pa_s", type=float)
    p = what.add_parser("seal"); p.add_argument("hand", type=int); p.add_argument("state", choices=["on", "off", "auto"])
    p = what.add_parser("valve-open", help="the hand's valve fails open (vents whatever is commanded)")
    p.add_argument("hand", type=int); p.add_argument("state", choices=["on", "off"])
    p = what.add_parser("power-cycle", help="the hand's height module reboots"); p.add_argument("hand", type=int)
    p = what.add_parser("bus-gone"); p.add_argument("--for-s", type=float, default=None)
    what.add_parser("bus-restore")
    return parser


def _check_network(args) -> None:
    if args.interface != "udp_multicast" or args.allow_lan:
        return
    names = [name for _, name in socket.if_nameindex()]
    if names != ["lo"]:
        raise SystemExit(f"balloon-hand-sim: network interfaces {names} are visible; udp_multicast must not "
                         f"leave this machine. Run under tools/isolated (loopback-only netns) or pass --allow-lan.")


def _inject(args) -> None:
    bus = BusConfig(args.interface, args.channel)
    with SimControlClient.connect(bus, args.control_node_id) as client:
        if args.what == "drive-fault":
            client.inject_drive_fault(args.hand, args.code, args.persistent)
        elif args.what == "clear-drive-fault":
            client.clear_drive_fault(args.hand)
        elif args.what == "block":
            client.block_motion(args.hand, args.state == "on")
        elif args.what == "heartbeat":
            (client.resume_heartbeat if args.state == "on" else client.stop_heartbeat)(args.node)
        elif args.what == "leak":
            client.vacuum_leak(args.hand, args.rate_pa_s)
        elif args.what == "seal":
            client.set_sealed(args.hand, None if args.state == "auto" else args.state == "on")
        elif args.what == "valve-open":
            client.valve_fails_open(args.hand, args.state == "on")
        elif args.what == "power-cycle":
            client.power_cycle(args.hand)
        elif args.what == "bus-gone":
            client.bus_gone(args.for_s)
        elif args.what == "bus-restore":
            client.bus_restore()
    print(f"balloon-hand-sim: {args.what} done", flush=True)


def _run(args) -> None:
    logging.basicConfig(level=getattr(logging, str(args.log_level).upper(), logging.WARNING),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    config = load_config(args.config)
    bus = BusConfig(args.interface, args.channel)
    sim = VirtualFixture(config, control_node_id=args.control_node_id).start(bus)
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    print(f"balloon-hand-sim ready: nodes {sim.node_ids}, control node {args.control_node_id}, "
          f"{bus.interface} {bus.channel}", flush=True)
    try:
        done.wait()
    finally:
        sim.stop()
        print("balloon-hand-sim stopped", flush=True)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0].startswith("-"):
        argv.insert(0, "run")
    args = _parser().parse_args(argv)
    try:
        _check_network(args)
        _inject(args) if args.command == "inject" else _run(args)
    except BalloonHandIoError as exc:
        print(f"balloon-hand-sim: {exc}", file=sys.stderr, flush=True)
        return 2 if isinstance(exc, ConfigError) else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
