"""`python -m fx.bench ARGS` is `fx bench ARGS`."""

import sys

from fx import cli

raise SystemExit(cli.main(["bench", *sys.argv[1:]]))
