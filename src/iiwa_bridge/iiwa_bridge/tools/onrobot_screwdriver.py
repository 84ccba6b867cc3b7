"""OnRobot Screwdriver through the OnRobot Compute Box's XML-RPC interface.

What this relies on (no official OnRobot XML-RPC reference was available; document any
difference you find on the real Compute Box here):

- Transport: XML-RPC over HTTP at ``http://<compute box>:41414/`` (the port public Compute Box
  clients use). Every call takes the tool index ``t_index`` first (0: single tool, 1/2: dual
  quick changer primary/secondary).
- Commands: ``sd_tighten(t_index, force_N:int, screw_length_mm:float, torque_Nm:float)``,
  ``sd_loosen(t_index, force_N:int, screw_length_mm:float)``,
  ``sd_move_shank(t_index, position_mm:int)``, ``sd_stop(t_index)``; state:
  ``sd_get_screwdriver_busy``, ``sd_get_shank_busy``, ``sd_get_command_results``,
  ``sd_get_error_code``, ``sd_get_achieved_torque``, ``sd_get_current_torque``,
  ``sd_get_shank_position``, ``sd_get_force``; ``cb_is_device_connected(t_index, 0x80)``.
  Method names and the 0x80 device type as used by public Compute Box clients (e.g. the
  takuya-ki/onrobot-sd repository); not checked against an OnRobot document.
- Command results (OnRobot user manual, "Screwdriver" feedback variables, ``sd_Command_results``):
  0 no additional result data, 1 unknown command, 2 not screwing in, 3 timeout waiting for torque,
  4 torque exceeded prematurely, 5 unable to loosen screw, 6 shank reached the end, 7 shank
  obstructed during move. The manual also documents ``-1``: XML-RPC command failed.
- Error code bits (``sd_get_error_code``, as decoded by the same public clients): 0x04 safety
  circuit triggered, 0x08 not calibrated, 0xF0 initialisation error (0x10 shank stall current not
  reached .. 0x70 index mark value changed), 0x100 wrong quick changer, 0x200 wrong power supply.
- Parameter ranges (OnRobot Screwdriver data): force 18..30 N, screw length 0..35 mm, torque
  0..5 N·m, shank stroke 0..55 mm.

Units at this API are SI (N, m, N·m); millimetres exist only on the wire.

Reconnection: a Compute Box that reboots (or the simulated cell's server that restarts) leaves
the client's kept-alive HTTP connection dead. A call that fails on the transport drops the
proxy (its connection and the resolved address) and builds a new one from the URL, then tries
again, at most ``reconnect_attempts`` times ``reconnect_delay_s`` apart, before raising
:class:`~iiwa_bridge.errors.ToolCommunicationError` naming the URL. Queries and ``sd_stop`` are
retried on any transport error; a motion command (``sd_tighten``, ``sd_loosen``,
``sd_move_shank``) only when the connection was refused, i.e. the box cannot have received it:
a command whose answer was lost may be running, and sending it twice would screw twice.
"""
from __future__ import annotations

import http.client
import socket
import threading
import time
import xmlrpc.client
from dataclasses import dataclass
from enum import IntEnum

from ..errors import ToolCommunicationError, ToolError, ToolTimeoutError

SCREWDRIVER_DEVICE_TYPE = 0x80
DEFAULT_URL = "http://192.168.1.1:41414/"
#: commands that move the tool: retried only when the box cannot have received them
MOTION_METHODS = frozenset({"sd_tighten", "sd_loosen", "sd_move_shank"})


class CommandResult(IntEnum):
    NONE = 0
    UNKNOWN_COMMAND = 1
    NOT_SCREWING_IN = 2
    TORQUE_TIMEOUT = 3
    TORQUE_EXCEEDED = 4
    UNABLE_TO_LOOSEN = 5
    SHANK_END = 6
    SHANK_OBSTRUCTED = 7


COMMAND_RESULT_TEXT = {
    CommandResult.NONE: "no additional result data",
    CommandResult.UNKNOWN_COMMAND: "unknown command",
    CommandResult.NOT_SCREWING_IN: "not screwing in",
    CommandResult.TORQUE_TIMEOUT: "timeout waiting for torque",
    CommandResult.TORQUE_EXCEEDED: "torque exceeded prematurely",
    CommandResult.UNABLE_TO_LOOSEN: "unable to loosen screw",
    CommandResult.SHANK_END: "shank reached the end",
    CommandResult.SHANK_OBSTRUCTED: "shank obstructed during move",
}

ERROR_SAFETY_CIRCUIT = 0x04
ERROR_NOT_CALIBRATED = 0x08
ERROR_INIT_MASK = 0xF0
ERROR_WRONG_QUICK_CHANGER = 0x100
ERROR_WRONG_POWER_SUPPLY = 0x200
INIT_ERROR_TEXT = {
    0x10: "init error: shank stall current not reached",
    0x20: "init error: no shank index mark found",
    0x30: "init error: unable to home shank",
    0x40: "init error: invalid shank index placement",
    0x50: "init error: no torque index mark found",
    0x60: "init error: torque difference overflow",
    0x70: "init error: index mark value has changed (clean encoder disk)",
}


def describe_error_code(code: int) -> str:
    parts = []
    if code & ERROR_SAFETY_CIRCUIT:
        parts.append("safety circuit triggered")
    if code & ERROR_NOT_CALIBRATED:
        parts.append("not calibrated")
    if code & ERROR_INIT_MASK:
        parts.append(INIT_ERROR_TEXT.get(code & ERROR_INIT_MASK, f"init error 0x{code & 0xF0:02x}"))
    if code & ERROR_WRONG_QUICK_CHANGER:
        parts.append("wrong quick changer type")
    if code & ERROR_WRONG_POWER_SUPPLY:
        parts.append("wrong power supply type")
    return ", ".join(parts) or f"error code 0x{code:x}"


# ---------------------------------------------------------------------------- typed failures
class ScrewdriverError(ToolError):
    """Root of OnRobot Screwdriver failures."""


class ScrewdriverParameterError(ScrewdriverError, ValueError):
    """A command argument is outside the screwdriver's range (nothing was sent)."""


class ScrewdriverNotConnectedError(ScrewdriverError):
    """The Compute Box reports no screwdriver at the tool index."""


class ScrewdriverDeviceError(ScrewdriverError):
    """The screwdriver reports an error code (bit field, see ``describe_error_code``)."""

    def __init__(self, error_code: int):
        self.error_code = int(error_code)
        super().__init__(f"screwdriver error 0x{self.error_code:03x}: {describe_error_code(error_code)}")


class ScrewdriverCommandError(ScrewdriverError):
    """A command finished with a non-zero command result; ``code`` is the OnRobot result code."""

    code: CommandResult = CommandResult.NONE

    def __init__(self, command: str, code: int | None = None):
        if code is not None:
            self.code = CommandResult(code)
        self.command = command
        super().__init__(f"{command}: result {int(self.code)} ({COMMAND_RESULT_TEXT[self.code]})")


class UnknownCommandError(ScrewdriverCommandError):
    code = CommandResult.UNKNOWN_COMMAND


class NotScrewingInError(ScrewdriverCommandError):
    code = CommandResult.NOT_SCREWING_IN


class TorqueTimeoutError(ScrewdriverCommandError):
    code = CommandResult.TORQUE_TIMEOUT


class TorqueExceededError(ScrewdriverCommandError):
    code = CommandResult.TORQUE_EXCEEDED


class UnableToLoosenError(ScrewdriverCommandError):
    code = CommandResult.UNABLE_TO_LOOSEN


class ShankEndError(ScrewdriverCommandError):
    code = CommandResult.SHANK_END


class ShankObstructedError(ScrewdriverCommandError):
    code = CommandResult.SHANK_OBSTRUCTED


COMMAND_ERRORS: dict[CommandResult, type[ScrewdriverCommandError]] = {
    cls.code: cls for cls in (UnknownCommandError, NotScrewingInError, TorqueTimeoutError,
                              TorqueExceededError, UnableToLoosenError, ShankEndError,
                              ShankObstructedError)
}


def command_error(command: str, code: int) -> ScrewdriverCommandError:
    try:
        cls = COMMAND_ERRORS[CommandResult(code)]
    except ValueError:
        err = ScrewdriverCommandError(command, CommandResult.UNKNOWN_COMMAND)
        err.args = (f"{command}: unexpected result code {code}",)
        return err
    return cls(command)


@dataclass(frozen=True)
class ScrewdriverStatus:
    connected: bool
    busy: bool                 # screwdriver or shank busy
    shank_position_m: float
    force_n: float
    current_torque_nm: float
    achieved_torque_nm: float
    command_result: int
    error_code: int


class _TimeoutTransport(xmlrpc.client.Transport):
    def __init__(self, timeout_s: float):
        super().__init__()
        self._timeout_s = timeout_s

    def make_connection(self, host):
        conn = super().make_connection(host)
        conn.timeout = self._timeout_s
        return conn


class OnRobotScrewdriver:
    """Client of one OnRobot Screwdriver on a Compute Box.

    ``tighten``/``loosen``/``move_shank`` block until the tool is idle again and raise the typed
    :class:`ScrewdriverCommandError` subclass of its result code; ``start_*`` variants return at
    once (poll :meth:`busy`, then :meth:`finish`). Thread-safe (one lock around the proxy).

    Example:
        >>> sd = OnRobotScrewdriver("http://127.0.0.1:41414/")
        >>> sd.loosen(force_n=18, screw_length_m=0.008)
    """

    FORCE_RANGE_N = (18.0, 30.0)
    SCREW_LENGTH_RANGE_M = (0.0, 0.035)
    TORQUE_RANGE_NM = (0.0, 5.0)
    SHANK_RANGE_M = (0.0, 0.055)
    poll_period_s = 0.02

    def __init__(self, url: str = DEFAULT_URL, t_index: int = 0, timeout_s: float = 2.0,
                 bit_extender_m: float = 0.0, reconnect_attempts: int = 3,
                 reconnect_delay_s: float = 0.2):
        if reconnect_attempts < 1 or reconnect_delay_s < 0:
            raise ScrewdriverParameterError(f"reconnect_attempts must be >= 1 and reconnect_delay_s "
                                            f">= 0 (got {reconnect_attempts}, {reconnect_delay_s})")
        self.url = url
        self.t_index = int(t_index)
        self.shank_range_m = (self.SHANK_RANGE_M[0] + bit_extender_m,
                              self.SHANK_RANGE_M[1] + bit_extender_m)
        self.timeout_s = timeout_s
        self.reconnect_attempts = int(reconnect_attempts)
        self.reconnect_delay_s = float(reconnect_delay_s)
        self.reconnects = 0            # how often the proxy was rebuilt after a failure
        self._proxy = self._new_proxy()
        self._lock = threading.Lock()
        self._last_command = ""

    # -------------------------------------------------------------- transport
    def _new_proxy(self) -> xmlrpc.client.ServerProxy:
        return xmlrpc.client.ServerProxy(self.url, transport=_TimeoutTransport(self.timeout_s),
                                         allow_none=True)

    def _call(self, method: str, *args):
        last = None
        with self._lock:
            for attempt in range(self.reconnect_attempts):
                if attempt:
                    time.sleep(self.reconnect_delay_s)
                    self._proxy = self._new_proxy()
                    self.reconnects += 1
                try:
                    return getattr(self._proxy, method)(self.t_index, *args)
                except xmlrpc.client.Fault as exc:      # the box answered: no retry
                    raise ToolCommunicationError(f"{self.url} {method}: XML-RPC fault "
                                                 f"{exc.faultCode}: {exc.faultString}") from exc
                except (OSError, socket.timeout, http.client.HTTPException,
                        xmlrpc.client.ProtocolError) as exc:
                    last = exc
                    if method in MOTION_METHODS and not isinstance(exc, ConnectionRefusedError):
                        break
        tries = attempt + 1
        raise ToolCommunicationError(
            f"Compute Box at {self.url} {method}: {last} (after {tries} attempt{'s' if tries > 1 else ''})"
        ) from last

    @staticmethod
    def _check_range(name: str, value: float, bounds: tuple[float, float], unit: str) -> None:
        lo, hi = bounds
        if not lo - 1e-9 <= value <= hi + 1e-9:
            raise ScrewdriverParameterError(f"{name} {value} {unit} outside {lo}..{hi} {unit}")

    # -------------------------------------------------------------- state
    def connected(self) -> bool:
        return bool(self._call("cb_is_device_connected", SCREWDRIVER_DEVICE_TYPE))

    def busy(self) -> bool:
        return bool(self._call("sd_get_screwdriver_busy")) or bool(self._call("sd_get_shank_busy"))

    def status(self) -> ScrewdriverStatus:
        return ScrewdriverStatus(
            connected=self.connected(),
            busy=self.busy(),
            shank_position_m=float(self._call("sd_get_shank_position")) / 1000.0,
            force_n=float(self._call("sd_get_force")),
            current_torque_nm=float(self._call("sd_get_current_torque")),
            achieved_torque_nm=float(self._call("sd_get_achieved_torque")),
            command_result=int(self._call("sd_get_command_results")),
            error_code=int(self._call("sd_get_error_code")),
        )

    def check(self) -> None:
        """Raise if the tool is absent or reports an error code."""
        if not self.connected():
            raise ScrewdriverNotConnectedError(f"{self.url}: no screwdriver at tool index {self.t_index}")
        code = int(self._call("sd_get_error_code"))
        if code:
            raise ScrewdriverDeviceError(code)

    # -------------------------------------------------------------- commands (non-blocking)
    def _start(self, command: str, method: str, *args) -> None:
        self.check()
        ret = self._call(method, *args)
        if isinstance(ret, int) and ret == -1:
            raise ToolCommunicationError(f"{self.url} {method}: command failed (-1)")
        self._last_command = command

    def start_tighten(self, force_n: float, screw_length_m: float, torque_nm: float) -> None:
        self._check_range("force", force_n, self.FORCE_RANGE_N, "N")
        self._check_range("screw length", screw_length_m, self.SCREW_LENGTH_RANGE_M, "m")
        self._check_range("torque", torque_nm, self.TORQUE_RANGE_NM, "N·m")
        self._start("tighten", "sd_tighten", int(round(force_n)), float(screw_length_m * 1000.0),
                    float(torque_nm))

    def start_loosen(self, force_n: float, screw_length_m: float) -> None:
        self._check_range("force", force_n, self.FORCE_RANGE_N, "N")
        self._check_range("screw length", screw_length_m, self.SCREW_LENGTH_RANGE_M, "m")
        self._start("loosen", "sd_loosen", int(round(force_n)), float(screw_length_m * 1000.0))

    def start_move_shank(self, position_m: float) -> None:
        self._check_range("shank position", position_m, self.shank_range_m, "m")
        self._start("move_shank", "sd_move_shank", int(round(position_m * 1000.0)))

    def stop(self) -> None:
        self._call("sd_stop")

    def wait(self, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while self.busy():
            if time.monotonic() > deadline:
                self.stop()
                raise ToolTimeoutError(f"screwdriver {self._last_command or 'command'} still busy "
                                       f"after {timeout_s} s (stopped)")
            time.sleep(self.poll_period_s)

    def finish(self, command: str | None = None) -> None:
        """After the tool went idle: raise the typed error of its result or error code."""
        code = int(self._call("sd_get_error_code"))
        if code:
            raise ScrewdriverDeviceError(code)
        result = int(self._call("sd_get_command_results"))
        if result != CommandResult.NONE:
            raise command_error(command or self._last_command, result)

    # -------------------------------------------------------------- commands (blocking)
    def tighten(self, force_n: float, screw_length_m: float, torque_nm: float,
                timeout_s: float = 30.0) -> float:
        """Tighten to ``torque_nm``; returns the achieved torque [N·m]."""
        self.start_tighten(force_n, screw_length_m, torque_nm)
        self.wait(timeout_s)
        self.finish("tighten")
        return float(self._call("sd_get_achieved_torque"))

    def loosen(self, force_n: float, screw_length_m: float, timeout_s: float = 30.0) -> None:
        self.start_loosen(force_n, screw_length_m)
        self.wait(timeout_s)
        self.finish("loosen")

    def move_shank(self, position_m: float, timeout_s: float = 10.0) -> float:
        """Move the shank to ``position_m``; returns the reached position [m]."""
        self.start_move_shank(position_m)
        self.wait(timeout_s)
        self.finish("move_shank")
        return float(self._call("sd_get_shank_position")) / 1000.0
