"""Scenario S4: add a payload to the plant during a flight and watch the autopilot absorb it.

It takes off (or joins a flight already under way), waits for a steady hover, sets
``SIM_PAYLOAD_KG`` on the plant's simulation-control port (PARAM_SET, as any MAVLink
parameter), then reports every second of vehicle time how the altitude error and the
autopilot's mass estimate (NAMED_VALUE_FLOAT ``MPC_MASS``) evolve.

    python gcs-scripts/payload.py --kg 1.1                     # instance 0 default ports
    python gcs-scripts/payload.py --kg 1.1 --check --land      # exit 1 unless it recovers

Exit status 0 on success (with --check: altitude back within --tol-m and the mass estimate
within --mass-tol of the payload), 1 otherwise.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field

from .monitor import MASS_NAME


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="payload.py", description=__doc__.splitlines()[0])
    p.add_argument("--url", default="udpin:0.0.0.0:14550", help="autopilot GCS link, pymavlink URL (default %(default)s)")
    p.add_argument("--sim-control", default="udpout:127.0.0.1:19560", help="plant sim-control port (default %(default)s)")
    p.add_argument("--kg", type=float, default=1.1, help="payload to add, kg (default %(default)s: the seed's case)")
    p.add_argument("--takeoff-alt", type=float, default=2.5, help="if on the ground: take off to this altitude, m")
    p.add_argument("--settle", type=float, default=5.0, help="steady hover needed before the payload, vehicle s")
    p.add_argument("--watch", type=float, default=40.0, help="watch this long after the payload, vehicle s")
    p.add_argument("--tol-m", type=float, default=0.02, help="altitude tolerance for --check, m (default %(default)s)")
    p.add_argument("--mass-tol", type=float, default=0.05, help="relative mass-estimate tolerance for --check")
    p.add_argument("--mass-name", default=MASS_NAME, help="NAMED_VALUE_FLOAT with the extra-mass estimate, kg")
    p.add_argument("--check", action="store_true", help="exit 1 unless altitude and mass estimate converge")
    p.add_argument("--keep", action="store_true", help="leave the payload on at the end (default: remove it)")
    p.add_argument("--land", action="store_true", help="land and wait for disarm at the end")
    p.add_argument("--timeout", type=float, default=600.0, help="wall-clock cap, s")
    return p.parse_args(argv)


@dataclass
class Track:
    """Altitude (from LOCAL_POSITION_NED) and the mass estimate, in vehicle time."""

    mass_name: str
    alt: list[tuple[float, float]] = field(default_factory=list)
    mass: list[tuple[float, float]] = field(default_factory=list)

    def feed(self, msg) -> None:
        t = msg.get_type()
        if t == "LOCAL_POSITION_NED" and msg.get_srcComponent() == 1:
            self.alt.append((msg.time_boot_ms * 1e-3, -msg.z))
        elif t == "NAMED_VALUE_FLOAT":
            name = msg.name.decode() if isinstance(msg.name, bytes) else msg.name
            if name.rstrip("\x00") == self.mass_name:
                self.mass.append((msg.time_boot_ms * 1e-3, msg.value))

    def latest(self, series, default=math.nan) -> float:
        return series[-1][1] if series else default

    def mean_since(self, series, t0: float) -> float:
        vals = [v for t, v in series if t >= t0]
        return sum(vals) / len(vals) if vals else math.nan

    @staticmethod
    def window(series, t_now: float, span_s: float, min_n: int = 3):
        """Values of the last ``span_s`` seconds, widened to ``min_n`` samples; None if too short."""
        if len(series) < min_n or series[0][0] > t_now - span_s:
            return None
        vals = [v for t, v in series if t >= t_now - span_s]
        return vals if len(vals) >= min_n else [v for _, v in series[-min_n:]]

    def tail_mean(self, series, t_now: float, span_s: float) -> float:
        vals = self.window(series, t_now, span_s) or [v for _, v in series[-3:]]
        vals = [v for v in vals if not math.isnan(v)]
        return sum(vals) / len(vals) if vals else math.nan


def run(args) -> int:
    from .link import Link, LinkError

    track = Track(args.mass_name)
    gcs = Link(args.url, on_message=track.feed, wall_cap_min_s=60.0)
    ctl = Link(args.sim_control)
    try:
        hb = gcs.wait_heartbeat(30.0)
        print(f"vehicle {hb.get_srcSystem()} heard; mode {gcs.flight_mode()}", flush=True)
        if not gcs.armed():
            print(f"on the ground: arm and take off to {args.takeoff_alt:.2f} m", flush=True)
            gcs.spin(1.0)
            if gcs.arm() != 0:
                raise LinkError("arming refused")
            if gcs.takeoff(args.takeoff_alt) != 0:
                raise LinkError("takeoff refused")
            ref = args.takeoff_alt
        else:
            gcs.spin(2.0)
            ref = track.tail_mean(track.alt, gcs.vehicle_time_s, 2.0)
            print(f"in flight: holding {ref:.3f} m as the reference", flush=True)

        # A steady hover: the samples of the last --settle seconds (at least 3 of them: telemetry
        # rates are wall-clock, so in fast lockstep they are sparse in vehicle time) within 5 cm.
        def steady(_m) -> bool:
            recent = track.window(track.alt, gcs.vehicle_time_s, args.settle)
            return recent is not None and all(abs(a - ref) < 0.05 for a in recent)

        gcs.wait("steady hover", steady, 120.0)
        t_inject = gcs.vehicle_time_s
        m0 = track.tail_mean(track.mass, t_inject, 2.0)
        print(f"steady at {track.latest(track.alt):.3f} m; mass estimate {m0:.3f} kg", flush=True)

        pv = ctl.param_set("SIM_PAYLOAD_KG", args.kg)
        if abs(pv.value - args.kg) > 1e-6:
            raise LinkError(f"plant kept SIM_PAYLOAD_KG at {pv.value} (asked {args.kg})")
        print(f"t {t_inject:8.1f} s: payload {args.kg:.3f} kg on (plant confirmed)", flush=True)
        print("    dt s    alt m   err cm   mass est kg", flush=True)

        worst = 0.0
        settled_at = None
        next_print = t_inject
        while gcs.vehicle_time_s < t_inject + args.watch:
            gcs.recv(0.1)
            alt = track.latest(track.alt)
            err = alt - ref
            t_alt = track.alt[-1][0] if track.alt else -math.inf
            if t_alt >= next_print:
                print(f"  {t_alt - t_inject:6.1f} {alt:8.3f} {100 * err:8.1f} {track.latest(track.mass):12.3f}", flush=True)
                next_print = t_alt + 1.0
            worst = min(worst, err)
            if abs(err) > args.tol_m:
                settled_at = None
            elif settled_at is None:
                settled_at = gcs.vehicle_time_s
        final_err = track.tail_mean(track.alt, gcs.vehicle_time_s, 2.0) - ref
        mass = track.tail_mean(track.mass, gcs.vehicle_time_s, 2.0)
        mass_err = (mass - args.kg) / args.kg if args.kg else math.nan
        print(
            f"result: worst sag {100 * worst:.1f} cm; final error {100 * final_err:.2f} cm"
            + (f", within {100 * args.tol_m:.0f} cm from {settled_at - t_inject:.1f} s" if settled_at else ", never settled")
            + f"; mass estimate {mass:.3f} kg for {args.kg:.3f} kg ({100 * mass_err:+.1f} %)",
            flush=True,
        )
        if not args.keep:
            ctl.param_set("SIM_PAYLOAD_KG", 0.0)
        if args.land:
            gcs.land()
            gcs.wait_disarmed(120.0)
            print("landed and disarmed", flush=True)
        ok = abs(final_err) <= args.tol_m and abs(mass_err) <= args.mass_tol
        if args.check and not ok:
            print("FAILED: did not recover within the tolerances", file=sys.stderr)
            return 1
        return 0
    except LinkError as e:
        print(f"FAILED: {e}", file=sys.stderr)
        return 1
    finally:
        gcs.close()
        ctl.close()


def main(argv=None) -> int:
    args = parse_args(argv)
    import signal

    def on_alarm(*_):
        raise TimeoutError

    signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(int(args.timeout))
    try:
        return run(args)
    except TimeoutError:
        print(f"FAILED: not done within {args.timeout:.0f} s of wall time", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
