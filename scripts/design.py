#!/usr/bin/env python3
"""``python scripts/design.py ...``: the same as ``flexrocket design ...``.

A plain file, not an installed module: the command lives in :mod:`flexrocket_env.cli.design`.
"""

import sys

from flexrocket_env.cli.design import main

if __name__ == "__main__":
    sys.exit(main())
