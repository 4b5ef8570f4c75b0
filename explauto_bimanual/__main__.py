"""``python -m explauto_bimanual``: the command-line interface (:mod:`explauto_bimanual.cli`)."""

import sys

from explauto_bimanual.cli import main

sys.exit(main())
