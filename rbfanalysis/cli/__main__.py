"""``python -m rbfanalysis.cli``: the ``rbfanalysis`` command."""

import sys

from . import main

sys.exit(main())
