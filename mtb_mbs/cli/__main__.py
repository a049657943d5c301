"""``python -m mtb_mbs.cli ...``: the same as the console script `mtb-mbs`."""
import sys

from mtb_mbs.cli.app import main

if __name__ == "__main__":     # not when a worker process re-imports the main module
    sys.exit(main())
