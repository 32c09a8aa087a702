"""``python -m smarpod_pin``: the ``smarpod-pin`` command line."""

import sys

from .cli import main

sys.exit(main())
