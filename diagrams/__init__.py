"""The robot's diagram, its tasks and its programs."""

import sys as _sys

if _sys.argv[:1] == ["-m"]:  # `python -m diagrams.PROGRAM` or `analysis.PROGRAM`, pydrake not yet loaded:
    import os as _os
    import signal as _signal

    # Ctrl-C or SIGTERM while it loads ends it with 130 or 143, without a traceback; nothing is
    # written yet, so the exit is immediate (an exception raised here could land inside
    # importlib's own callbacks, which ignore it). diagrams.cli.run_program takes over from there.
    _signal.signal(_signal.SIGINT, lambda *_: _os._exit(130))
    _signal.signal(_signal.SIGTERM, lambda *_: _os._exit(143))
