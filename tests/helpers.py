"""What the tests share that is not a fixture: a refusal checked (``refused``), a throw path's
run reused (``each_throw_simulated_once``), a scenario from inline YAML, a program run with its
stderr on a pseudo-terminal, and the browser's screenshot of a replay. Fixtures live in
conftest.py; a test module imports this module, never another test module."""

from __future__ import annotations

import contextlib
import io
import os
import pathlib
import pty
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pytest

from analysis.shared.paper_table_render import BEGIN_MARKER, END_MARKER
from diagrams import registry
from diagrams.throw import paths, records
from diagrams.throw.scenario import load_scenario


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


@contextlib.contextmanager
def each_throw_simulated_once():
    """Within it, a throw path's run (``diagrams.throw.paths``: the fast and the reference path) is
    simulated once per (path, the scenario's exact repr, c, ψ, seed) and its RunRecord reused:
    a throw is a deterministic function of those, on any task of the scenario (what
    ``analysis.shared.throw_studies.SharedThrows`` relies on; tests/test_throw.py's same-seed test and
    tests/test_paths.py's second task of a scenario, bit for bit, check it). Only the
    simulation is reused: every ThrowTask still scores the record, logs the throw to its own
    log and returns a new ThrowResult, so a program or script run inside it does and writes
    all it does outside. A path with a Meshcat simulates every throw (the animation is the
    throw's own). The RunRecord's Context is the first run's, from another task's diagram
    perhaps: nothing run inside should read a throw's Context (figure8's arm logs do).
    Yields the records, by key."""
    done: dict[tuple, records.RunRecord] = {}

    def once(real):
        def run(self, c, psi, seed):
            if self.meshcat is not None:
                return real(self, c, psi, seed)
            key = (type(self).__name__, repr(self.scenario), float(c),
                   None if psi is None else float(psi), int(seed))
            if key not in done:
                done[key] = real(self, c, psi, seed)
            return done[key]
        return run

    with pytest.MonkeyPatch.context() as mp:
        for cls in (paths.FastPath, paths.ReferencePath):
            mp.setattr(cls, "run", once(cls.run))
        yield done


def scenario_from_yaml(text: str):
    """A scenario from inline YAML text; what it leaves out is the default (paper.yaml)."""
    return load_scenario(data=text)


ROOT = pathlib.Path(__file__).resolve().parent.parent


def read_terminal(master: int, chunks: list) -> None:
    """Appends what a pseudo-terminal's master reads to chunks until its writer closes it."""
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # the writer closed the terminal
            break
        if not data:
            break
        chunks.append(data)


def run_with_a_terminal_for_stderr(*argv, cwd):
    """Runs a program with stderr on a pseudo-terminal; returns (code, stdout, terminal text)."""
    master, slave = pty.openpty()
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT), COLUMNS="100")
    proc = subprocess.Popen([sys.executable, *argv], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks = []
    read_terminal(master, chunks)
    out = proc.stdout.read().decode()
    code = proc.wait(timeout=300)
    os.close(master)
    return code, out, b"".join(chunks).decode(errors="replace")


PAPER_TABLE_README = f"# Project\n\nintro\n\n{BEGIN_MARKER}\nold table\n{END_MARKER}\n\nthe rest\n"


CHROMIUM = next((p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome"))
                 if p), None)
browser = pytest.mark.skipif(CHROMIUM is None, reason="no Chromium on this machine "
                             "(apt-get install chromium)")
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
WIDTH, HEIGHT = 1200, 800
MAX_SESSION_MB = 10.0


def screenshot(html: pathlib.Path, png: pathlib.Path):
    """Opens html headless; returns (pixels H×W×3, JS errors, outside requests, overlay text)."""
    from PIL import Image
    from playwright.sync_api import sync_playwright

    errors, outside = [], []
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as p:
        browser = p.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
            viewport={"width": WIDTH, "height": HEIGHT})
        try:
            page = browser.new_page()
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("request", lambda r: outside.append(r.url)
                    if not r.url.startswith(("file:", "data:", "blob:")) else None)
            page.goto(html.as_uri(), wait_until="load")
            page.wait_for_selector("canvas", timeout=20_000)
            page.wait_for_timeout(2500)  # the scene's commands, and the throw's animation
            page.screenshot(path=str(png))
            overlay = page.inner_text("#throw-overlay")
        finally:
            browser.close()
    pixels = np.asarray(Image.open(png).convert("RGB")).astype(int)
    return pixels, errors, outside, overlay


def fraction(pixels, mask_fn, x0, x1, y0=0.0, y1=1.0) -> float:
    """The share of the region (fractions of width and height) whose pixels satisfy mask_fn."""
    h, w, _ = pixels.shape
    region = pixels[int(y0 * h):int(y1 * h), int(x0 * w):int(x1 * w)]
    r, g, b = region[..., 0], region[..., 1], region[..., 2]
    return float(np.mean(mask_fn(r, g, b)))


def not_white(r, g, b):
    return (r < 235) | (g < 235) | (b < 235)


def keep(png: pathlib.Path, name: str) -> None:
    folder = os.environ.get("REPLAY_SCREENSHOT_DIR")
    if folder:
        pathlib.Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copyfile(png, pathlib.Path(folder) / name)


# Every task the task-neutral tests run: diagrams' own, found by the registry, and the toy of
# tests/toy_task by its module (a task of one's own, which a worker finds by importing it).
# Fixed at import, the same on every xdist worker whether or not the toy was imported first.
EVERY_TASK = sorted(n for n, s in registry.tasks().items() if s.module.startswith("diagrams.")) \
    + ["tests.toy_task"]
