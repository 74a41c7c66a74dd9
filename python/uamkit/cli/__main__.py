"""``python -m uamkit.cli``: the ``uamkit`` command line (:func:`uamkit.cli.main`)."""

import sys

from uamkit.cli import main

sys.exit(main())
