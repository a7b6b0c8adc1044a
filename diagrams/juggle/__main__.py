"""`python -m diagrams.juggle`: the program of diagrams.juggle.program."""

import sys

from diagrams.juggle.program import main

if __name__ == "__main__":
    sys.exit(main())
