"""The memo's figures and studies, measured on the simulated robot."""

import diagrams  # noqa: F401  (its start-up handlers: Ctrl-C or SIGTERM while pydrake loads)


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
