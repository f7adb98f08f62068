"""``python -m ctc.cli``: the ``ctc`` command."""

import sys

from ctc.cli.app import main

sys.exit(main())
