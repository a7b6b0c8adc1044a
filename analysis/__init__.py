"""The memo's figures and studies, measured on the simulated robot."""

import sys as _sys

if _sys.argv[:1] == ["-m"]:  # `python -m analysis.PROGRAM`, and pydrake is not loaded yet:
    import signal as _signal  # Ctrl-C or SIGTERM while it loads ends it with 130 or 143,
    # without a traceback (diagrams.cli.run_program takes over from there)
    _signal.signal(_signal.SIGINT, lambda *_: _sys.exit(130))
    _signal.signal(_signal.SIGTERM, lambda *_: _sys.exit(143))


def _matplotlib_config_dir() -> None:
    """Where matplotlib's config folder cannot be made (an unwritable HOME), a temporary one,
    removed at exit: matplotlib would make one too, but with two lines of warning on stderr,
    where a refusal promises one."""
    import os
    if os.environ.get("MPLCONFIGDIR"):
        return
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    path = os.path.join(base, "matplotlib")
    try:
        os.makedirs(path, exist_ok=True)
        if os.access(path, os.W_OK):
            return
    except OSError:
        pass
    import atexit
    import shutil
    import tempfile
    os.environ["MPLCONFIGDIR"] = folder = tempfile.mkdtemp(prefix="matplotlib-")
    atexit.register(shutil.rmtree, folder, True)


_matplotlib_config_dir()
