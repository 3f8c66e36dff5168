#!/usr/bin/env python3
"""``python scripts/reproduce.py ...``: the same as ``flexrocket reproduce ...``.

A plain file, not an installed module: the command lives in :mod:`flexrocket_env.cli.reproduce`.
"""

import sys

from flexrocket_env.cli.reproduce import main

if __name__ == "__main__":
    sys.exit(main())
