"""The robot's diagram, its tasks and its programs."""

import sys as _sys

if _sys.argv[:1] == ["-m"]:  # `python -m diagrams.PROGRAM`, and pydrake is not loaded yet:
    import signal as _signal  # Ctrl-C or SIGTERM while it loads ends it with 130 or 143,
    # without a traceback (diagrams.cli.run_program takes over from there)
    _signal.signal(_signal.SIGINT, lambda *_: _sys.exit(130))
    _signal.signal(_signal.SIGTERM, lambda *_: _sys.exit(143))
