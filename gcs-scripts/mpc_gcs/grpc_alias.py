"""Run a classic-API script against ``mavsdk-grpc`` as if its imports said ``mavsdk``.

mavsdk-grpc's own migration advice is to write ``import mavsdk_grpc as mavsdk``; this does
exactly that for every ``mavsdk`` and ``mavsdk.<plugin>`` import of an unmodified script:

    python -m mpc_gcs.grpc_alias gcs-scripts/mission_grpc.py --mission square
"""

import importlib
import runpy
import sys


def install() -> None:
    import mavsdk_grpc

    sys.modules["mavsdk"] = mavsdk_grpc
    for name in ("action", "core", "mission", "mission_raw", "param", "telemetry", "info", "offboard"):
        sys.modules[f"mavsdk.{name}"] = importlib.import_module(f"mavsdk_grpc.{name}")


def main() -> None:
    if len(sys.argv) < 2:
        raise SystemExit("usage: python -m mpc_gcs.grpc_alias SCRIPT [ARGS...]")
    install()
    script = sys.argv[1]
    sys.argv = sys.argv[1:]
    runpy.run_path(script, run_name="__main__")


if __name__ == "__main__":
    main()
