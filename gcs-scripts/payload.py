#!/usr/bin/env python3
"""Runs `mpc_gcs.payload` from a checkout: `python gcs-scripts/payload.py --help`."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mpc_gcs.payload import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
