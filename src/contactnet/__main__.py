"""`python -m contactnet ...`: the same command line as the `contactnet` script."""

import sys

from contactnet.cli import main

sys.exit(main())
