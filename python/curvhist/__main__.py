"""``python -m curvhist``: the same as the ``curvhist`` command."""

import sys

from .cli import main

sys.exit(main())
