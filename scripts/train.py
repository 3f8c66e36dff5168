#!/usr/bin/env python3
"""``python scripts/train.py ...``: the same as ``flexrocket train ...``.

A plain file, not an installed module: the command lives in :mod:`flexrocket_env.cli.train`.
"""

import sys

from flexrocket_env.cli.train import main

if __name__ == "__main__":
    sys.exit(main())
