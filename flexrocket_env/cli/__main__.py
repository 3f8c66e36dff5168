"""``python -m flexrocket_env.cli SUBCOMMAND ...``: the ``flexrocket`` command."""

import sys

from flexrocket_env.cli import main

sys.exit(main())
