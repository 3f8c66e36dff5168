#!/usr/bin/env python3
"""``python scripts/montecarlo.py ...``: the same as ``flexrocket montecarlo ...``.

A plain file, not an installed module: the command lives in :mod:`flexrocket_env.cli.montecarlo`.
"""

import sys

from flexrocket_env.cli.montecarlo import main

if __name__ == "__main__":
    sys.exit(main())
