#!/usr/bin/env python3
"""``python scripts/evaluate.py ...``: the same as ``flexrocket evaluate ...``.

A plain file, not an installed module: the command lives in :mod:`flexrocket_env.cli.evaluate`.
"""

import sys

from flexrocket_env.cli.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
