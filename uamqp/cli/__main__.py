"""``python -m uamqp.cli``: the same as the ``uamqp`` command."""

import sys

from uamqp.cli.main import main

sys.exit(main())
