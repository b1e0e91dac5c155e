"""``python -m curvhist.cli``: the same as the ``curvhist`` command."""

import sys

from . import main

sys.exit(main())
