#!/usr/bin/env python3
"""``python scripts/benchmark.py ...``: the same as ``flexrocket bench ...``.

A plain file, not an installed module: the command lives in :mod:`flexrocket_env.cli.bench`.
"""

import sys

from flexrocket_env.cli.bench import main

if __name__ == "__main__":
    sys.exit(main())
