"""Fault injection into a running :class:`VirtualFixture` from another process, over the bus.

The simulator serves a *control node* (sim-only, default node id 100, no heartbeat) whose
manufacturer-specific objects trigger the same injections as the Python API; this client
writes them by SDO on its own default SDO channel, so it never disturbs the master's SDO
traffic to the fixture devices.

=========  ===============================================  ==========================
object     meaning                                          sub-index
=========  ===============================================  ==========================
0x2000     inject drive fault: EMCY code (0 clears cause)   hand id
0x2001     next injected fault is persistent (0/1)          hand id
0x2002     motion blocked -> following error (0/1)          hand id
0x2010     heartbeat producer enabled (0/1)                 node id
0x2020     vacuum leak rate [Pa/s]                          hand id
0x2021     seal mode (0 auto, 1 sealed, 2 open)             hand id
0x2022     valve fails open: vents regardless (0/1)         hand id
0x2023     power cycle the height module (write 1)          hand id
0x2030     bus gone for N ms (0 restores, 0xFFFFFFFF: on)   -
=========  ===============================================  ==========================
"""
from __future__ import annotations

from typing import Optional

import canopen
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from ..canopen_devices import open_network
from ..config import BusConfig
from ..errors import SdoAbortError, SdoTimeoutError
from .control_node import BUS_GONE_FOREVER, SEAL_AUTO, SEAL_OPEN, SEAL_SEALED, control_dictionary

__all__ = ["SimControlClient", "DEFAULT_CONTROL_NODE_ID"]

DEFAULT_CONTROL_NODE_ID = 100


class SimControlClient:
    """SDO client of the simulator's control node.

    Args:
        network: an open canopen network on the simulator's bus (another process may own the
            fixture master on the same bus).
        node_id: the control node's id (``balloon-hand-sim --control-node-id``).
    """

    def __init__(self, network: canopen.Network, node_id: int = DEFAULT_CONTROL_NODE_ID,
                 sdo_timeout_s: float = 0.5):
        self.network = network
        self.node = canopen.RemoteNode(node_id, control_dictionary())
        self.node.sdo.RESPONSE_TIMEOUT = sdo_timeout_s
        network.add_node(self.node)
        self._owns_network = False

    @classmethod
    def connect(cls, bus: BusConfig, node_id: int = DEFAULT_CONTROL_NODE_ID) -> "SimControlClient":
        """Open the bus and return a client that closes it on :meth:`close`."""
        client = cls(open_network(bus), node_id)
        client._owns_network = True
        return client

    def close(self) -> None:
        if self._owns_network:
            self.network.disconnect()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _write(self, index: int, subindex: int, value: int) -> None:
        try:
            entry = self.node.sdo[index]
            (entry if index == 0x2030 else entry[subindex]).raw = value
        except SdoAbortedError as exc:
            raise SdoAbortError(self.node.id, index, subindex, exc.code, str(exc)) from None
        except SdoCommunicationError as exc:
            raise SdoTimeoutError(self.node.id, index, subindex, str(exc)) from None

    def _read(self, index: int, subindex: int) -> int:
        try:
            entry = self.node.sdo[index]
            return (entry if index == 0x2030 else entry[subindex]).raw
        except SdoAbortedError as exc:
            raise SdoAbortError(self.node.id, index, subindex, exc.code, str(exc)) from None
        except SdoCommunicationError as exc:
            raise SdoTimeoutError(self.node.id, index, subindex, str(exc)) from None

    def inject_drive_fault(self, hand_id: int, code: int = 0x2310, persistent: bool = False) -> None:
        self._write(0x2001, hand_id, int(persistent))
        self._write(0x2000, hand_id, code)

    def clear_drive_fault(self, hand_id: int) -> None:
        self._write(0x2000, hand_id, 0)

    def drive_fault_code(self, hand_id: int) -> int:
        return self._read(0x2000, hand_id)

    def block_motion(self, hand_id: int, blocked: bool = True) -> None:
        self._write(0x2002, hand_id, int(blocked))

    def stop_heartbeat(self, node_id: int) -> None:
        self._write(0x2010, node_id, 0)

    def resume_heartbeat(self, node_id: int) -> None:
        self._write(0x2010, node_id, 1)

    def vacuum_leak(self, hand_id: int, rate_pa_s: float) -> None:
        self._write(0x2020, hand_id, int(round(rate_pa_s)))

    def set_sealed(self, hand_id: int, sealed: Optional[bool]) -> None:
        self._write(0x2021, hand_id, SEAL_AUTO if sealed is None else SEAL_SEALED if sealed else SEAL_OPEN)

    def valve_fails_open(self, hand_id: int, failed: bool = True) -> None:
        self._write(0x2022, hand_id, int(failed))

    def valve_failed_open(self, hand_id: int) -> bool:
        return bool(self._read(0x2022, hand_id))

    def power_cycle(self, hand_id: int) -> None:
        self._write(0x2023, hand_id, 1)

    def bus_gone(self, duration_s: Optional[float] = None) -> None:
        """The fixture's devices leave the bus (the control node stays) for ``duration_s`` or until
        :meth:`bus_restore`."""
        self._write(0x2030, 0, BUS_GONE_FOREVER if duration_s is None else max(1, int(duration_s * 1000)))

    def bus_restore(self) -> None:
        self._write(0x2030, 0, 0)
