#!/usr/bin/env python3
"""Runs `mpc_gcs.monitor` from a checkout: `python gcs-scripts/monitor.py --help`."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mpc_gcs.monitor import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
