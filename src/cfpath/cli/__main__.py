"""``python -m cfpath.cli``: the ``cfpath`` command."""

import sys

from .commands import main

sys.exit(main())
