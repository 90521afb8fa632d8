#!/usr/bin/env python3
"""Runs `mpc_gcs.fleet_mavsdk` from a checkout: `python gcs-scripts/fleet_mavsdk.py --help`."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mpc_gcs.fleet_mavsdk import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
