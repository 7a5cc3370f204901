"""``python -m diagrams``: the command-line interface (``diagrams.cli``)."""
import sys

from diagrams.cli import main

sys.exit(main())
