"""What the refusal tests share: a refusal is exit code 2 and one line on stderr, no traceback,
nothing on stdout (``refused``); and nothing is built or simulated before it (the ``no_robot``
fixture of tests/conftest.py)."""

from __future__ import annotations

import contextlib
import io


def refused(capsys, program, argv) -> str:
    """Runs ``program(argv)``; its one stderr line, after checking it is a refusal."""
    with contextlib.redirect_stdout(io.StringIO()) as out:
        code = program(argv)
    err = capsys.readouterr().err
    assert code == 2, (argv, code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, (argv, err)
    assert "Traceback" not in err and "error:" in lines[0], err
    assert out.getvalue() == "", out.getvalue()
    return lines[0]
