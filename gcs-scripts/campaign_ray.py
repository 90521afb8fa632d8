#!/usr/bin/env python3
"""Run an `mpc-sitl campaign` on Ray: one Ray task per flight, each running the binary
(`mpc-sitl campaign SPEC --only K --controller C`) on a worker and returning its JSON (and the
flight's decimated path). The results are the same files as the local runner's
(`OUT/flights/<controller>-<kkkk>.json`, `OUT/paths/...`); finished flights are skipped on a
rerun; at the end the local binary makes the table and the figures (`--report-only`).

    python gcs-scripts/campaign_ray.py campaign.toml --out out/campaign/x          # local Ray
    python gcs-scripts/campaign_ray.py campaign.toml --address auto                 # a cluster
    python gcs-scripts/campaign_ray.py campaign.toml --address ray://head:10001 --ship-binary

How the binary reaches the workers (docs/campaigns.md): `--binary PATH` that exists at the same
path on every node (a shared file system, or a container image that has it), or
`--ship-binary`, which uploads it with the job as the runtime_env working_dir.
The spec (and its mission file) travel with each task as text.

Needs `ray` (gcs-scripts/requirements-ray.txt, its own venv `.venv-ray`: scripts/setup-python.sh --ray).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def default_binary() -> Path:
    env = os.environ.get("MPC_SITL_BIN_DIR")
    dirs = [Path(env)] if env else []
    dirs += [REPO / "target" / "release", REPO / "target" / "debug"]
    for d in dirs:
        if (d / "mpc-sitl").exists():
            return d / "mpc-sitl"
    return dirs[-1] / "mpc-sitl"


def fly_one(binary: str, spec_name: str, spec_text: str, mission: tuple[str, bytes] | None,
            k: int, controller: str) -> dict:
    """One flight on this machine: write the spec (and its mission file) to a scratch folder, run
    the binary on flight k, return the JSON and path texts. Runs inside a Ray task."""
    exe = binary if os.path.isabs(binary) else os.path.join(os.getcwd(), binary)
    with tempfile.TemporaryDirectory(prefix="mpc-sitl-ray-") as tmp:
        spec = Path(tmp) / spec_name
        spec.write_text(spec_text)
        if mission is not None:
            m = Path(tmp) / mission[0]
            m.parent.mkdir(parents=True, exist_ok=True)
            m.write_bytes(mission[1])
        out = Path(tmp) / "out"
        cmd = [exe, "campaign", str(spec), "--only", str(k), "--controller", controller,
               "--out", str(out), "--jobs", "1"]
        p = subprocess.run(cmd, capture_output=True, text=True)
        fid = f"{controller}-{k:04d}"
        js = out / "flights" / f"{fid}.json"
        if p.returncode != 0 or not js.exists():
            raise RuntimeError(f"{fid}: {' '.join(cmd)} exited {p.returncode}: {p.stderr[-2000:]}")
        path = out / "paths" / f"{fid}.csv"
        return {"id": fid, "json": js.read_text(), "path": path.read_text() if path.exists() else ""}


def write_atomic(path: Path, text: str) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def jobs_of(spec: dict, only_controller: str | None) -> list[tuple[int, str]]:
    ctrls = [c for c in spec["controllers"] if only_controller in (None, c)]
    return [(k, c) for k in range(int(spec["flights"])) for c in ctrls]


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="campaign_ray.py", description=__doc__.split("\n\n")[0])
    p.add_argument("spec", type=Path, help="the campaign file (TOML)")
    p.add_argument("--out", type=Path, help="output folder (default out/campaign/<spec stem>)")
    p.add_argument("--address", help="Ray cluster address (auto, ray://host:10001); default: a local Ray")
    p.add_argument("--num-cpus", type=int, help="CPUs of the local Ray instance (default: all)")
    p.add_argument("--binary", type=Path, default=None, help="mpc-sitl on the workers (default: this checkout's)")
    p.add_argument("--ship-binary", action="store_true",
                   help="upload the binary with the job (runtime_env working_dir) instead of a shared path")
    p.add_argument("--controller", help="fly only this controller")
    p.add_argument("--no-report", action="store_true", help="skip the local table and figures")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    import ray  # late: --help works without ray

    spec_text = args.spec.read_text()
    try:
        spec = tomllib.loads(spec_text)
    except tomllib.TOMLDecodeError as e:
        print(f"{args.spec}: {e}", file=sys.stderr)
        return 2
    binary = (args.binary or default_binary()).resolve()
    out = args.out or Path("out/campaign") / args.spec.stem
    # The binary checks the file (every field, with its name in the error) before anything flies.
    check = subprocess.run([str(binary), "campaign", str(args.spec), "--out", str(out), "--report-only"],
                           capture_output=True, text=True)
    if check.returncode != 0:
        print(check.stderr.strip(), file=sys.stderr)
        return 2
    (out / "flights").mkdir(parents=True, exist_ok=True)
    (out / "paths").mkdir(parents=True, exist_ok=True)
    mission = None
    mfile = spec.get("mission", {}).get("file")
    if mfile and not os.path.isabs(mfile):
        mission = (mfile, (args.spec.parent / mfile).read_bytes())

    runtime_env = None
    task_binary = str(binary)
    ship_dir = None
    if args.ship_binary:
        ship_dir = tempfile.mkdtemp(prefix="mpc-sitl-ship-")
        shutil.copy2(binary, Path(ship_dir) / "mpc-sitl")
        runtime_env = {"working_dir": ship_dir}
        task_binary = "mpc-sitl"  # relative: the task's cwd is the unpacked working_dir
    init_kw = {"address": args.address, "runtime_env": runtime_env, "log_to_driver": False}
    if args.address is None:
        init_kw["num_cpus"] = args.num_cpus
        init_kw["include_dashboard"] = False
    ray.init(**{k: v for k, v in init_kw.items() if v is not None})
    try:
        remote = ray.remote(num_cpus=1, max_retries=1)(fly_one)
        todo = [(k, c) for k, c in jobs_of(spec, args.controller)
                if not (out / "flights" / f"{c}-{k:04d}.json").exists()]
        total = len(jobs_of(spec, args.controller))
        print(f"campaign {args.spec.stem} on Ray: {total} flights, {total - len(todo)} already done, "
              f"{len(todo)} to fly on {int(ray.cluster_resources().get('CPU', 0))} CPUs", flush=True)
        pending = [remote.remote(task_binary, args.spec.name, spec_text, mission, k, c) for k, c in todo]
        t0, done, failed = time.monotonic(), 0, []
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            done += 1
            try:
                r = ray.get(ready[0])
                write_atomic(out / "paths" / f"{r['id']}.csv", r["path"])
                write_atomic(out / "flights" / f"{r['id']}.json", r["json"])
                line = r["id"]
            except Exception as e:  # a task that failed: reported, retried on the next run
                failed.append(str(e))
                line = f"failed: {e}"
            el = time.monotonic() - t0
            eta = el / done * (len(todo) - done)
            print(f"[{total - len(todo) + done:>4}/{total}] {line}  | {el:.0f} s elapsed, ETA {eta:.0f} s", flush=True)
    finally:
        ray.shutdown()
        if ship_dir:
            shutil.rmtree(ship_dir, ignore_errors=True)
    if not args.no_report:
        rep = subprocess.run([str(binary), "campaign", str(args.spec), "--out", str(out), "--report-only"])
        if rep.returncode != 0:
            return 1
    if failed:
        print(f"{len(failed)} flight(s) failed (rerun to retry them)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
