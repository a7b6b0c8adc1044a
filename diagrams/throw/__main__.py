"""`python -m diagrams.throw`: the program of diagrams.throw.program."""

import sys

from diagrams.throw.program import main

if __name__ == "__main__":
    sys.exit(main())
