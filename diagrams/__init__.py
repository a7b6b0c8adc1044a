"""The robot's tasks (a package each: diagrams/throw/, diagrams/juggle/), what they share, and
their programs."""

import sys as _sys

if _sys.argv[:1] == ["-m"]:  # `python -m diagrams.PROGRAM` or `analysis.PROGRAM`, pydrake not yet loaded:
    import os as _os
    import signal as _signal

    # Ctrl-C or SIGTERM while it loads ends it with 130 or 143, without a traceback; nothing is
    # written yet, so the exit is immediate (an exception raised here could land inside
    # importlib's own callbacks, which ignore it). diagrams.cli.run_program takes over from there.
    _signal.signal(_signal.SIGINT, lambda *_: _os._exit(130))
    _signal.signal(_signal.SIGTERM, lambda *_: _os._exit(143))

    def _refuse(reason: str) -> None:
        argv = getattr(_sys, "orig_argv", [])
        prog = f"python -m {argv[argv.index('-m') + 1]}" if "-m" in argv[:-1] else "python"
        _sys.stderr.write(f"{prog}: error: {reason}\n")
        _sys.stderr.flush()
        _os._exit(2)

    # Environments pydrake cannot start in: one line that says what to set, not its traceback.
    try:
        _os.getcwd()
    except OSError:
        _refuse("the working folder no longer exists; run from a folder that does")
    import locale as _locale

    if not _sys.flags.utf8_mode and _locale.getpreferredencoding(False).replace("-", "").lower() != "utf8":
        _refuse(f"the locale's encoding is {_locale.getpreferredencoding(False)}, and pydrake reads "
                "its files as UTF-8: set LC_ALL=C.UTF-8 (or PYTHONUTF8=1)")
