"""The one transport seam of the DynPick driver: a pyserial port, opened 921600 8N1.

Protocol code never touches pyserial: it calls :meth:`SerialTransport.write` and
:meth:`SerialTransport.read` only. Every failure of the device (unplugged USB adapter, a pty
whose master closed, a path that does not exist yet) comes out as
:class:`~ft_sensor_node.errors.DeviceDisconnectedError`, after which the transport is closed and
:meth:`SerialTransport.open` may be called again: that is how the driver reconnects.
"""
from __future__ import annotations

import threading
from typing import Optional

import serial

from ft_sensor_node.dynpick_protocol import BAUDRATE
from ft_sensor_node.errors import DeviceDisconnectedError


class SerialTransport:
    """A serial port that can be (re)opened, written and read with a fixed per-call timeout.

    Args:
        port: device path, e.g. ``/dev/ttyUSB0`` or a pty slave / symlink to one.
        baudrate: bit/s; the DynPick uses 921600.
        timeout_s: longest one :meth:`read` call blocks waiting for bytes [s].
        write_timeout_s: longest one :meth:`write` call blocks [s].

    Thread safety: writes are serialised by a lock, so another thread may send a command
    (e.g. the hardware offset reset) while the reader thread is blocked in :meth:`read`.
    """

    def __init__(self, port: str, baudrate: int = BAUDRATE, timeout_s: float = 0.01,
                 write_timeout_s: float = 0.5):
        if not port:
            raise DeviceDisconnectedError("no serial port given")
        self.port = port
        self.baudrate = int(baudrate)
        self.timeout_s = float(timeout_s)
        self.write_timeout_s = float(write_timeout_s)
        self._serial: Optional[serial.Serial] = None
        self._write_lock = threading.Lock()

    @property
    def is_open(self) -> bool:
        return self._serial is not None and self._serial.is_open

    def open(self) -> None:
        """Open the port (no-op when open). Raises DeviceDisconnectedError when it cannot."""
        if self.is_open:
            return
        try:
            self._serial = serial.Serial(
                self.port, baudrate=self.baudrate, bytesize=serial.EIGHTBITS,
                parity=serial.PARITY_NONE, stopbits=serial.STOPBITS_ONE,
                timeout=self.timeout_s, write_timeout=self.write_timeout_s,
                xonxoff=False, rtscts=False, dsrdtr=False)
        except (serial.SerialException, OSError, ValueError) as exc:
            self._serial = None
            raise DeviceDisconnectedError(f"cannot open {self.port}: {exc}") from exc

    def close(self) -> None:
        ser, self._serial = self._serial, None
        if ser is not None:
            try:
                ser.close()
            except (serial.SerialException, OSError):
                pass

    def _require(self) -> serial.Serial:
        ser = self._serial
        if ser is None or not ser.is_open:
            raise DeviceDisconnectedError(f"{self.port} is not open")
        return ser

    def write(self, data: bytes) -> None:
        """Send bytes; on failure close the port and raise DeviceDisconnectedError."""
        ser = self._require()
        try:
            with self._write_lock:
                ser.write(data)
        except (serial.SerialException, OSError) as exc:
            self.close()
            raise DeviceDisconnectedError(f"write to {self.port} failed: {exc}") from exc

    def read(self, size: int) -> bytes:
        """Up to ``size`` bytes, waiting at most ``timeout_s``; b"" when nothing came."""
        ser = self._require()
        try:
            return ser.read(size)
        except (serial.SerialException, OSError, TypeError) as exc:
            # pyserial raises TypeError when the port is closed under a blocked read
            self.close()
            raise DeviceDisconnectedError(f"read from {self.port} failed: {exc}") from exc

    def read_available(self) -> bytes:
        """Whatever is already buffered, without waiting."""
        ser = self._require()
        try:
            n = ser.in_waiting
            return ser.read(n) if n else b""
        except (serial.SerialException, OSError) as exc:
            self.close()
            raise DeviceDisconnectedError(f"read from {self.port} failed: {exc}") from exc

    def in_waiting(self) -> int:
        """Bytes received by the OS and not read yet (the input backlog), without reading them."""
        ser = self._require()
        try:
            return int(ser.in_waiting)
        except (serial.SerialException, OSError) as exc:
            self.close()
            raise DeviceDisconnectedError(f"read from {self.port} failed: {exc}") from exc

    def discard_input(self) -> None:
        """Drop bytes received but not read yet."""
        ser = self._require()
        try:
            ser.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            self.close()
            raise DeviceDisconnectedError(f"flush of {self.port} failed: {exc}") from exc

    def __enter__(self) -> "SerialTransport":
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()
