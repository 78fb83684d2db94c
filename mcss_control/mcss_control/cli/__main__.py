"""`python -m mcss_control.cli`: the `mcss` command line (what ./mcss and the Makefile run)."""
import sys

from mcss_control.cli.app import main

if __name__ == "__main__":
    sys.exit(main())
