"""A MAVLink probe that looks like a PX4 vehicle to MAVSDK and records what it is sent.

Not a simulator: it never flies. The client-side tests use it to check what *our*
conversions put on the wire (which MISSION_ITEM_INTs a ``.plan`` becomes through each
mavsdk major) without needing the autopilot; every flight test uses the real processes.
"""

from __future__ import annotations

import os
import socket
import threading
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mav  # noqa: E402

HOME = (46.5191, 6.5668, 400.0)
SENSORS = 1 | 2 | 4 | 8 | 32 | 268435456  # gyro, accel, mag, baro, GPS, PREARM


class ProbeVehicle:
    def __init__(self, client_port: int):
        self.client = ("127.0.0.1", client_port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.mav = mav.MAVLink(_Writer(self), srcSystem=1, srcComponent=1)
        self.mav.robust_parsing = True
        self.items: list = []
        self.commands: list = []
        self._expect = 0
        self._incoming: list = []
        self._stop = threading.Event()
        self._t0 = time.monotonic()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(2)
        self.sock.close()

    def send(self, msg) -> None:
        self.mav.send(msg)

    def _boot_ms(self) -> int:
        return int((time.monotonic() - self._t0) * 1000)

    def _streams(self) -> None:
        m = self.mav
        m.heartbeat_send(mav.MAV_TYPE_QUADROTOR, mav.MAV_AUTOPILOT_PX4, 1, 4 << 16 | 1 << 24, mav.MAV_STATE_STANDBY)
        m.sys_status_send(SENSORS, SENSORS, SENSORS, 100, 12000, -1, 90, 0, 0, 0, 0, 0, 0)
        m.extended_sys_state_send(0, mav.MAV_LANDED_STATE_ON_GROUND)
        m.global_position_int_send(self._boot_ms(), int(HOME[0] * 1e7), int(HOME[1] * 1e7), int(HOME[2] * 1000), 0, 0, 0, 0, 0)
        m.attitude_quaternion_send(self._boot_ms(), 1, 0, 0, 0, 0, 0, 0)

    def _home(self) -> None:
        self.mav.home_position_send(int(HOME[0] * 1e7), int(HOME[1] * 1e7), int(HOME[2] * 1000), 0, 0, 0, [1, 0, 0, 0], 0, 0, 0)

    def _run(self) -> None:
        next_stream = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_stream:
                self._streams()
                next_stream = now + 0.25
            try:
                data, _ = self.sock.recvfrom(4096)
            except socket.timeout:
                continue
            except OSError:
                return
            for msg in self.mav.parse_buffer(data) or []:
                self._handle(msg)

    def _handle(self, msg) -> None:
        t = msg.get_type()
        if t == "COMMAND_LONG":
            self.commands.append((msg.command, msg.param1, msg.param2, msg.param3))
            self.mav.command_ack_send(msg.command, mav.MAV_RESULT_ACCEPTED, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
            if msg.command == mav.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 242:
                self._home()
            elif msg.command == mav.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 148:
                caps = 4 | 8 | 16 | 128 | 8192
                self.mav.autopilot_version_send(caps, 1 << 24, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 1)
        elif t == "MISSION_COUNT":
            self._incoming = []
            self._expect = msg.count
            self.mav.mission_request_int_send(msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type)
        elif t == "MISSION_ITEM_INT":
            if msg.seq == len(self._incoming):
                self._incoming.append(msg)
            if len(self._incoming) < self._expect:
                self.mav.mission_request_int_send(msg.get_srcSystem(), msg.get_srcComponent(), len(self._incoming), msg.mission_type)
            else:
                self.items = list(self._incoming)
                self.mav.mission_ack_send(msg.get_srcSystem(), msg.get_srcComponent(), mav.MAV_MISSION_ACCEPTED, msg.mission_type)


class _Writer:
    def __init__(self, probe: ProbeVehicle):
        self.probe = probe

    def write(self, buf: bytes) -> None:
        try:
            self.probe.sock.sendto(buf, self.probe.client)
        except OSError:
            pass
