"""A pymavlink ground-station link with the vehicle clock, and the microservices the scripts use
(commands, parameters, mission transfer) written out message by message.

Waits are measured on vehicle time: every received message with ``time_boot_ms`` (or
``time_usec``) advances :attr:`Link.vehicle_time_s`. A wall-clock cap (``wall_cap_s``) ends
a wait whose vehicle clock stopped, so nothing hangs when a process died.
"""

from __future__ import annotations

import math
import os
import socket
import struct
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

os.environ.setdefault("MAVLINK20", "1")  # send MAVLink 2 from the first packet
from pymavlink import mavutil  # noqa: E402

mav = mavutil.mavlink

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


class LinkError(RuntimeError):
    """An expected reply that did not come, or came with a refusal."""


@dataclass
class ParamValue:
    name: str
    value: float
    type: int
    index: int
    count: int


def _param_name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.rstrip("\x00")


class Link:
    """One MAVLink connection (a pymavlink URL such as ``udpin:0.0.0.0:14550``).

    ``tlog`` records every received message in the ``.tlog`` format pymavlink's own tools
    (``mavlogdump.py``, ``mavgraph.py``) read. ``on_message`` sees every message.
    """

    def __init__(
        self,
        url: str,
        tlog: Optional[str] = None,
        source_system: int = 255,
        source_component: int = 190,
        on_message: Optional[Callable] = None,
        wall_cap_factor: float = 4.0,
        wall_cap_min_s: float = 30.0,
        min_wall_s: float = 3.0,
        rcvbuf_bytes: Optional[int] = None,
    ):
        self.url = url
        self.conn = mavutil.mavlink_connection(
            url, source_system=source_system, source_component=source_component, autoreconnect=True
        )
        port = getattr(self.conn, "port", None)
        if port is not None and rcvbuf_bytes:
            # A recorder wants a deep buffer (lockstep streams burst far faster than real time);
            # request/reply users do not: a backlog delays every reply behind it.
            try:
                port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf_bytes)
            except OSError:
                pass
        # pymavlink's setup_logfile() is silently skipped on UDP links, so we write the
        # .tlog ourselves: 8-byte big-endian Unix time in us, then the raw frame.
        self.tlog = open(tlog, "wb") if tlog else None
        self.on_message = on_message
        self.wall_cap_factor = wall_cap_factor
        self.wall_cap_min_s = wall_cap_min_s
        self.min_wall_s = min_wall_s
        self.boot_ms = 0
        self.last: dict[str, object] = {}
        self.statustexts: list[tuple[float, int, str]] = []
        self.target_system = 1
        self.target_component = 1

    def close(self) -> None:
        try:
            if self.tlog is not None:
                self.tlog.close()
                self.tlog = None
            self.conn.close()
        except OSError:
            pass

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def mav(self):
        return self.conn.mav

    @property
    def vehicle_time_s(self) -> float:
        return self.boot_ms * 1e-3

    # -- receiving ---------------------------------------------------------------------------

    def recv(self, timeout_s: float = 0.1):
        msg = self.conn.recv_match(blocking=True, timeout=timeout_s)
        if msg is None:
            return None
        t = msg.get_type()
        if t == "BAD_DATA":
            return None
        if self.tlog is not None:
            self.tlog.write(struct.pack(">Q", int(time.time() * 1e6) & ~3) + msg.get_msgbuf())
        if msg.get_srcSystem() == self.target_system or t == "HEARTBEAT":
            tb = getattr(msg, "time_boot_ms", None)
            if isinstance(tb, int) and tb > 0 and msg.get_srcComponent() == 1:
                self.boot_ms = max(self.boot_ms, tb)
        self.last[t] = msg
        if t == "STATUSTEXT":
            self.statustexts.append((self.vehicle_time_s, msg.severity, msg.text))
        if self.on_message is not None:
            self.on_message(msg)
        return msg

    def drain(self, max_s: float = 0.05) -> None:
        """Handle the messages already queued (at most ``max_s`` of wall time)."""
        end = time.monotonic() + max_s
        while time.monotonic() < end and self.recv(0.005) is not None:
            pass

    def wait(
        self,
        what: str,
        match: Callable[[object], bool],
        timeout_s: float,
        types: Optional[Iterable[str]] = None,
    ):
        """The first message for which ``match(msg)`` holds, within ``timeout_s`` of vehicle time."""
        types = set(types) if types else None
        wall_cap = max(self.wall_cap_min_s, self.wall_cap_factor * timeout_s)
        wall0 = time.monotonic()
        t0 = self.vehicle_time_s
        while True:
            msg = self.recv(0.05)
            if msg is not None and (types is None or msg.get_type() in types) and match(msg):
                return msg
            if t0 == 0.0 and self.vehicle_time_s > 0.0:
                t0 = self.vehicle_time_s
            # In lockstep the vehicle clock may outrun wall-clock round trips: give those min_wall_s.
            if t0 > 0.0 and self.vehicle_time_s - t0 > timeout_s and time.monotonic() - wall0 > self.min_wall_s:
                raise LinkError(f"{what}: not within {timeout_s:.1f} s of vehicle time")
            if time.monotonic() - wall0 > wall_cap:
                raise LinkError(f"{what}: not within {wall_cap:.0f} s of wall time")

    def wait_wall(self, what: str, match: Callable[[object], bool], timeout_s: float, types=None):
        """Like :meth:`wait`, on wall time: for replies that come within the link's latency."""
        types = set(types) if types else None
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            msg = self.recv(0.05)
            if msg is not None and (types is None or msg.get_type() in types) and match(msg):
                return msg
        raise LinkError(f"{what}: no reply within {timeout_s:.1f} s")

    def spin(self, vehicle_s: float) -> None:
        """Receive (and record) for ``vehicle_s`` of vehicle time."""
        t_end = self.vehicle_time_s + vehicle_s
        self.wait(f"{vehicle_s:.1f} s of vehicle time", lambda m: self.vehicle_time_s >= t_end, vehicle_s + 1.0)

    def spin_wall(self, wall_s: float) -> None:
        """Receive (and record) for ``wall_s`` of wall time: stream rates are wall-clock."""
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            self.recv(0.05)

    def wait_heartbeat(self, timeout_s: float = 30.0):
        """The autopilot's heartbeat (component 1, not a GCS); locks the target system."""
        hb = self.wait_wall(
            "autopilot HEARTBEAT",
            lambda m: m.get_srcComponent() == 1 and m.type != mav.MAV_TYPE_GCS,
            timeout_s,
            types=["HEARTBEAT"],
        )
        self.target_system = hb.get_srcSystem()
        self.target_component = 1
        self.conn.target_system = self.target_system
        self.conn.target_component = 1
        return hb

    # -- state -------------------------------------------------------------------------------

    def armed(self) -> bool:
        hb = self.last.get("HEARTBEAT")
        return bool(hb is not None and hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)

    def flight_mode(self) -> str:
        hb = self.last.get("HEARTBEAT")
        return mavutil.mode_string_v10(hb) if hb is not None else "?"

    # -- commands ----------------------------------------------------------------------------

    def command_long(self, command: int, *params: float, timeout_s: float = 3.0, target_component=None):
        """Send COMMAND_LONG and return the COMMAND_ACK result (MAV_RESULT).

        Re-sent with the next ``confirmation`` when no ACK comes (three tries over ``timeout_s``),
        as the MAVLink command protocol and MAVSDK do: at lockstep speed the telemetry can fill
        this process's receive buffer while it is busy, and the kernel then drops datagrams, an
        ACK among them."""
        p = list(params) + [0.0] * (7 - len(params))
        tc = self.target_component if target_component is None else target_component
        tries = 3
        for confirmation in range(tries):
            self.mav.command_long_send(self.target_system, tc, command, confirmation, *p[:7])
            try:
                ack = self.wait_wall(
                    f"COMMAND_ACK for {command}",
                    lambda m: m.command == command,
                    timeout_s / tries,
                    types=["COMMAND_ACK"],
                )
                return ack.result
            except LinkError:
                if confirmation == tries - 1:
                    raise
        raise AssertionError("unreachable")

    def set_mode_px4(self, main_mode: int, sub_mode: int = 0) -> int:
        return self.command_long(
            mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main_mode, sub_mode
        )

    def arm(self, arm: bool = True) -> int:
        return self.command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if arm else 0.0)

    def takeoff(self, alt_m: float = math.nan) -> int:
        return self.command_long(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, alt_m)

    def land(self) -> int:
        return self.command_long(mav.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)

    def wait_disarmed(self, timeout_s: float) -> None:
        self.wait(
            "disarmed",
            lambda m: not (m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED) and m.get_srcComponent() == 1,
            timeout_s,
            types=["HEARTBEAT"],
        )

    # -- parameters --------------------------------------------------------------------------

    def param_set(self, name: str, value: float, ptype: int = MAV_PARAM_TYPE_REAL32, timeout_s: float = 3.0) -> ParamValue:
        """PARAM_SET and the PARAM_VALUE echo (the new value, or the old one on a refusal)."""
        if ptype == MAV_PARAM_TYPE_INT32 and math.isfinite(value):
            # Bytewise encoding (AUTOPILOT_VERSION capability 16): int32 bits in the float field.
            wire = struct.unpack("<f", struct.pack("<i", int(value)))[0]
        else:
            wire = value
        # A changed parameter is announced on every link after its reply, as PX4 does (its
        # parameter manager sends the reply, then the change to all links): read what is queued
        # first, so an earlier set's announcement is not taken for this set's reply.
        self.drain()
        for attempt in range(3):
            self.mav.param_set_send(self.target_system, self.target_component, name.encode(), wire, ptype)
            try:
                return self._param_reply(name, timeout_s)
            except LinkError:
                if attempt == 2:
                    raise
        raise AssertionError("unreachable")

    def param_get(self, name: str, timeout_s: float = 3.0) -> ParamValue:
        self.mav.param_request_read_send(self.target_system, self.target_component, name.encode(), -1)
        return self._param_reply(name, timeout_s)

    def param_list(self, timeout_s: float = 10.0) -> dict[str, ParamValue]:
        self.mav.param_request_list_send(self.target_system, self.target_component)
        got: dict[str, ParamValue] = {}
        count = None
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and (count is None or len(got) < count):
            m = self.recv(0.1)
            if m is not None and m.get_type() == "PARAM_VALUE":
                pv = self._decode_param(m)
                got[pv.name] = pv
                count = pv.count
        if count is None or len(got) < count:
            raise LinkError(f"PARAM_REQUEST_LIST: got {len(got)} of {count} parameters")
        return got

    def _param_reply(self, name: str, timeout_s: float) -> ParamValue:
        m = self.wait_wall(
            f"PARAM_VALUE {name}",
            lambda m: _param_name(m.param_id) == name,
            timeout_s,
            types=["PARAM_VALUE"],
        )
        return self._decode_param(m)

    @staticmethod
    def _decode_param(m) -> ParamValue:
        value = m.param_value
        if m.param_type == MAV_PARAM_TYPE_INT32:
            value = float(struct.unpack("<i", struct.pack("<f", value))[0])
        return ParamValue(_param_name(m.param_id), value, m.param_type, m.param_index, m.param_count)

    # -- missions ----------------------------------------------------------------------------

    def mission_upload(self, items, mission_type: int = 0, timeout_s: float = 5.0) -> int:
        """Upload :class:`mpc_gcs.missions.Item` s with MISSION_ITEM_INT; returns the MISSION_ACK type."""
        self.mav.mission_count_send(self.target_system, self.target_component, len(items), mission_type)
        sent = 0
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            m = self.recv(0.1)
            if m is None:
                continue
            t = m.get_type()
            if t in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and m.seq < len(items):
                it = items[m.seq]
                global_frame = it.frame in (0, 3, 5, 6)
                x = int(round(it.x * 1e7)) if global_frame else int(it.x)
                y = int(round(it.y * 1e7)) if global_frame else int(it.y)
                self.mav.mission_item_int_send(
                    self.target_system, self.target_component, m.seq, it.frame, it.command,
                    1 if m.seq == 0 else 0, int(it.autocontinue),
                    it.param1, it.param2, it.param3, it.param4, x, y, it.z, mission_type,
                )
                sent = max(sent, m.seq + 1)
                end = time.monotonic() + timeout_s
            elif t == "MISSION_ACK":
                return m.type
        raise LinkError(f"mission upload: no MISSION_ACK (sent {sent} of {len(items)} items)")

    def mission_download(self, mission_type: int = 0, timeout_s: float = 5.0) -> list:
        """The raw MISSION_ITEM_INT messages, in order."""
        from .missions import Item

        self.mav.mission_request_list_send(self.target_system, self.target_component, mission_type)
        cnt = self.wait_wall("MISSION_COUNT", lambda m: m.mission_type == mission_type, timeout_s, types=["MISSION_COUNT"])
        items = []
        for seq in range(cnt.count):
            for attempt in range(3):
                self.mav.mission_request_int_send(self.target_system, self.target_component, seq, mission_type)
                try:
                    m = self.wait_wall(f"MISSION_ITEM_INT {seq}", lambda m, s=seq: m.seq == s, timeout_s / 2, types=["MISSION_ITEM_INT"])
                    break
                except LinkError:
                    if attempt == 2:
                        raise
            global_frame = m.frame in (0, 3, 5, 6)
            items.append(
                Item(
                    m.command, m.frame, m.param1, m.param2, m.param3, m.param4,
                    m.x * 1e-7 if global_frame else float(m.x),
                    m.y * 1e-7 if global_frame else float(m.y),
                    m.z, bool(m.autocontinue),
                )
            )
        self.mav.mission_ack_send(self.target_system, self.target_component, mav.MAV_MISSION_ACCEPTED, mission_type)
        return items
