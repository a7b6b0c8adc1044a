"""What every study shares, whatever its task: its options, its outputs and how it runs.

Each study (figure5–8, model_family, noise_study, the juggle studies, ...) is ``measure(args,
scenario, log) -> dict``, ``plot(data, path)``, ``summary(data) -> str`` and a ``main(argv)``
that hands them to ``run_figure`` with its task's name (``task=``, a name in
``diagrams.registry``). ``run_figure`` parses the options, loads the scenario of the task's
family (another family's is refused in one line) and checks its outputs
(``diagrams.outputs``: OUT/NAME.png, OUT/NAME.json and the log can be written, and none is
the scenario or another of them), the scenario's m (``commands=``) and the script's own
``check`` (its seeds, a target its model cannot reach), all before the first attempt; then it
opens one ``AttemptLog`` (``--log``, default OUT/NAME.KIND.jsonl.xz) for the measuring
function to pass to every task it builds, so each attempt is written as it lands and nothing
is lost if the run is interrupted (a gzip temporary of one member a line, then one xz stream:
``diagrams.logs.read_attempt_log`` reads either). A run that made no attempt is refused (never
a figure of nothing). It writes OUT/NAME.png, OUT/NAME.json (every plotted number, compact
strict JSON; OUT/NAME.json.xz for the studies of ``XZ_JSON``) and the figure's own log, all
through temporaries renamed into place together (an interrupted run's attempts are kept in
OUT/NAME.KIND.interrupted.jsonl.xz), under a lock (OUT/.NAME.lock: one run at a time writes
a figure into a folder), and prints the two paths and a one-line summary. Errors and
stopping follow ``diagrams.cli.run_program``: one line on stderr and exit code 2; Ctrl-C
130; SIGTERM 143.

The sweeping scripts take ``--workers N`` (default: the machine's cores) and ``--dask
ADDRESS`` (``add_worker_options``); ``run_figure`` opens the ``diagrams.batch.Workers``
they ask for before the first attempt (a dask scheduler that cannot be reached is exit code
2) and hands it to the measuring function as ``args.pool``. Where the batches run changes
no number in any output, nor the order of the log.

The throw's studies share more (``analysis.shared.throw_studies``: the scenario they study,
their provenance, their sessions' checks, ``SharedThrows``); the small measures (units,
medians, intervals, the first true success) are ``analysis.shared.measures``. A script
imports these shared modules, never another script.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import pathlib
import re
import sys
from typing import Callable

import numpy as np
from tqdm import tqdm

from diagrams.batch import Workers
from diagrams.cli import (
    OneLineParser,
    UsageError,
    int_in,
    raise_if_terminated,
    run_program,
)
from diagrams.cli import seed as seed_type  # not to shadow the local name `seed`
from diagrams.logs import AttemptLog, json_file_bytes, read_json_file
from diagrams.outputs import RunFiles, folder_lock, writing
from diagrams.registry import load_for, spec_of
from diagrams.scenario_files import scenario_path

__all__ = ["MAX_WORKERS", "ProgressLog", "add_worker_options", "command_line", "expect_throws",
           "figure_parser", "open_workers", "progress_wanted", "run_figure", "study_parser"]

MAX_WORKERS = 64


def add_worker_options(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """--workers N (default: this machine's cores) and --dask ADDRESS."""
    p.add_argument("--workers", type=int_in(1, MAX_WORKERS), default=None,
                   help="processes to run the throws in (default: this machine's cores; "
                        "1: in this process); the numbers do not depend on it")
    p.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="run the throws on this dask.distributed scheduler instead "
                        "(e.g. tcp://host:8786)")
    return p


def open_workers(args) -> Workers:
    """The Workers that --workers/--dask ask for; UsageError if the scheduler is unreachable."""
    if not hasattr(args, "workers"):  # a script that does not sweep
        return Workers(1)
    if args.dask is None:
        return Workers(args.workers)
    if args.workers is not None:
        raise UsageError("--workers does not apply with --dask (the cluster has its own)")
    check_dask_address(args.dask)
    try:
        return Workers(dask=args.dask)
    except ImportError:
        raise UsageError("--dask needs dask.distributed (pip install 'dask[distributed]')") from None
    except OSError as e:
        raise UsageError(f"--dask {args.dask}: cannot connect: {e}") from None


_DASK_ADDRESS = re.compile(r"(?:(?:tcp|tls|ws|wss|ucx)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(\d{1,5})")


def check_dask_address(address: str) -> str:
    """A dask scheduler's address, [PROTOCOL://]HOST:PORT; UsageError otherwise (before a
    Client is made: a malformed one leaves a Client that hangs 10 s as it is collected)."""
    match = _DASK_ADDRESS.fullmatch(address)
    if match is None or not 1 <= int(match.group(2)) <= 65535:
        raise UsageError(f"--dask {address!r} is not a scheduler address "
                         "([tcp://]HOST:PORT, e.g. tcp://127.0.0.1:8786)")
    return address


class ProgressLog:
    """Passes every attempt's record on to an AttemptLog (if any) and advances a progress bar.

    The bar (tqdm, on stderr) shows the attempts done (``unit``: the task's word for one),
    their rate and, once the script says
    how many to expect (``expect``), the time left. It is silent unless ``enabled``
    (see ``progress_wanted``), and never writes to stdout, so --json output stays clean.
    """

    def __init__(self, log: AttemptLog | None = None, *, desc: str, enabled: bool, unit: str):
        self.log = log
        self.throws = 0  # the attempts written so far
        columns, lines = _stderr_size()
        self._bar = tqdm(desc=desc, unit=unit, file=sys.stderr, disable=not enabled,
                         leave=False, ncols=columns, nrows=lines)

    def expect(self, total: int) -> None:
        """The throws the run will make (or at most make), for the time left."""
        self._bar.total = total
        self._bar.refresh()

    def write(self, record: dict) -> None:
        if self.log is not None:
            self.log.write(record)
        self.throws += 1
        self._bar.update(1)
        raise_if_terminated()  # a SIGTERM stops the run at the next throw at the latest

    def close(self) -> None:
        self._bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _stderr_size() -> tuple[int, int]:
    """The terminal's columns and lines on stderr; 80 × 24 where it reports none (a new
    pseudo-terminal says 0 × 0, and tqdm draws nothing on a screen of no lines)."""
    try:
        size = os.get_terminal_size(sys.stderr.fileno())
    except (OSError, ValueError):
        return 80, 24
    return size.columns or 80, size.lines or 24


def expect_throws(log, total: int) -> None:
    """Tells a ProgressLog how many throws to expect (any other log ignores it)."""
    if isinstance(log, ProgressLog):
        log.expect(total)


def progress_wanted(args) -> bool:
    """A progress bar unless --quiet, and only on a terminal."""
    return not getattr(args, "quiet", False) and sys.stderr.isatty()


def scenario_input(files: RunFiles, name_or_path: str | None, option: str = "--scenario", *,
                   task: str) -> None:
    """Adds the scenario file a script reads (the task's default one if none) to its RunFiles."""
    if name_or_path is None:
        files.input(spec_of(task).default_scenario_path(), "the default scenario")
    else:
        files.input(scenario_path(name_or_path), option)




def add_seeds_option(p: argparse.ArgumentParser, *, per: str, default: int,
                     quick: int, high: int = 1000) -> None:
    """--seeds K, 1 … high: sessions per `per` (None in args: the script's default, or quick's)."""
    p.add_argument("--seeds", type=int_in(1, high), default=None,
                   help=f"sessions per {per} (default {default}; --quick {quick})")


def add_throws_option(p: argparse.ArgumentParser, *, of: str, default: int, quick: int) -> None:
    """--throws N: the throw budget of ``of`` (None in args: the script's default, or quick's)."""
    p.add_argument("--throws", type=int_in(1, 1000), default=None,
                   help=f"throw budget of {of} (default {default}; --quick {quick})")


def figure_parser(prog: str, description: str, *,
                  seed_help: str = "camera seed of the first throw",
                  workers: bool = False) -> argparse.ArgumentParser:
    """A parser with --out, --scenario, --seed, --quick and --log (and --workers and --dask,
    if the script sweeps); scripts add their own."""
    p = OneLineParser(prog=prog, description=description)
    p.add_argument("--out", default="out", help="output folder (default out/)")
    p.add_argument("--scenario", default=None,
                   help="scenario YAML file, or a name in diagrams/scenarios/")
    p.add_argument("--seed", type=seed_type, default=0, help=seed_help)
    p.add_argument("--quick", action="store_true", help="a coarse time step and fewer throws")
    p.add_argument("--log", default=None,
                   help="append every throw as a JSON line, plain or .gz (default: the figure's "
                        "own OUT/NAME.throws.jsonl.xz)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (there is none either when stderr is not a terminal)")
    if workers:
        add_worker_options(p)
    return p


def study_parser(prog: str, description: str, *, task: str) -> argparse.ArgumentParser:
    """A study's parser with --out and --scenario (one of the task's scenarios, default its
    own); scripts add their own."""
    spec = spec_of(task)
    p = OneLineParser(prog=prog, description=description)
    p.add_argument("--out", default="out", help="output folder (default out/)")
    p.add_argument("--scenario", default=None,
                   help=f"a {spec.name} scenario (default {spec.default_scenario_path().name})")
    return p


def command_line(prog: str, args) -> str:
    """The command that reproduces a run: --out, and the --scenario, --seed, --seeds and
    --quick it was given."""
    parts = [prog, "--out", str(args.out)]
    if args.scenario is not None:
        parts += ["--scenario", str(args.scenario)]
    if args.seed != 0:
        parts += ["--seed", str(args.seed)]
    if getattr(args, "seeds", None) is not None:
        parts += ["--seeds", str(args.seeds)]
    if args.quick:
        parts.append("--quick")
    return " ".join(parts)












# The studies whose JSON holds every session's throws (0.1–2 MB at full size; noise_filtering's
# through its log: ``analysis.noise_filtering.read_figure``): written as
# NAME.json.xz. The others' NAME.json (at most 40 kB) stays plain. Every figure's own log is
# NAME.throws.jsonl.xz (``AttemptLog``: a gzip temporary of one member a line as the throws land).
XZ_JSON = ("local_model", "modular", "noise_filtering", "transfer")


def figure_json_path(folder, name: str) -> pathlib.Path:
    """Where the figure NAME's JSON is in folder: NAME.json.xz for ``XZ_JSON``, else NAME.json."""
    return pathlib.Path(folder) / (f"{name}.json.xz" if name in XZ_JSON else f"{name}.json")


def figure_log_path(folder, name: str, kind: str = "throws") -> pathlib.Path:
    """The figure's own log in folder: NAME.throws.jsonl.xz (the juggle's NAME.hits.jsonl.xz)."""
    return pathlib.Path(folder) / f"{name}.{kind}.jsonl.xz"


def read_figure_json(folder, name: str):
    """The figure NAME's JSON in folder (``figure_json_path``), strict."""
    return read_json_file(figure_json_path(folder, name))


def compact_png(png: bytes) -> bytes:
    """The same picture, smaller: matplotlib writes RGBA; where every pixel is opaque the alpha
    channel says nothing and is dropped (RGB); a picture of at most 256 colours is stored as a
    palette of exactly its colours (``exact_palette``), and Pillow's ``optimize`` picks the
    smallest deflate. The pixels, the text chunks (matplotlib's Software) and the dpi are kept:
    on the committed figures 2066085 bytes became 1823712 (RGB), and figure5's 76721 became
    32155 as a palette; the others have 300 to 15000 colours (anti-aliasing), which no palette
    holds."""
    from PIL import Image, PngImagePlugin

    image = Image.open(io.BytesIO(png))
    image.load()
    info = PngImagePlugin.PngInfo()
    for key, value in image.text.items():
        info.add_text(key, value)
    extra = {"dpi": image.info["dpi"]} if "dpi" in image.info else {}
    if image.mode == "RGBA" and image.getextrema()[3] == (255, 255):
        image = image.convert("RGB")
    if image.mode == "RGB":
        image = exact_palette(image) or image
    out = io.BytesIO()
    image.save(out, format="PNG", optimize=True, pnginfo=info, **extra)
    return out.getvalue()


def exact_palette(image):
    """An RGB image as a palette ("P") image of exactly its colours, pixel for pixel, or None
    where it has more than 256 (no quantizing: a palette that would change a pixel is None)."""
    from PIL import Image

    if image.getcolors(256) is None:
        return None
    rgb = np.asarray(image, dtype=np.uint8)
    colours, index = np.unique(rgb.reshape(-1, 3), axis=0, return_inverse=True)
    palette = Image.fromarray(index.reshape(rgb.shape[:2]).astype(np.uint8), "P")
    palette.putpalette(colours.astype(np.uint8).tobytes())
    if not np.array_equal(np.asarray(palette.convert("RGB")), rgb):
        return None
    return palette


def save_png(fig, path, *, dpi: float) -> None:
    """Writes a matplotlib figure to path as a PNG at dpi, through ``compact_png``."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi)
    pathlib.Path(path).write_bytes(compact_png(buffer.getvalue()))


def run_figure(argv, *, prog: str, parser: argparse.ArgumentParser,
               name: str | Callable[[argparse.Namespace], str],
               measure: Callable[[argparse.Namespace, object, AttemptLog], dict],
               plot: Callable[[dict, pathlib.Path], None],
               summary: Callable[[dict], str],
               check: Callable[[argparse.Namespace, object], None] | None = None,
               commands: tuple[int, ...] | None = None,
               stored: Callable[[dict], dict] | None = None,
               task: str,
               log: str | None = "attempts",
               own_log: Callable[[pathlib.Path], AttemptLog] | None = None,
               made: Callable[[dict], int] | None = None) -> int:
    """Checks the input and outputs, measures, writes NAME.png and NAME.json; the exit code.

    ``task`` names the study's task in ``diagrams.registry``; ``--scenario`` is loaded by
    ``registry.load_for``, so a scenario of another task's family is refused in one line. ``name``
    is NAME, or a function of the parsed options that gives it. Before the first attempt (and
    before a worker starts): the scenario's m (its spec's ``commands``) is one of ``commands``
    (None: the study has no such check), and ``check(args, scenario)`` (the script's own: seeds, a
    target its model cannot reach) raises no ValueError; either is refused like bad input. A
    ValueError while measuring (a figure this scenario cannot give: no hits to fit) is reported so
    too, and so is a run that made no attempt (``made(data)``, where given, counts them; else the
    attempts written to the log): nothing is written of it.

    ``log``: the kind of the figure's own log, OUT/NAME.KIND.jsonl.xz ("attempts": the task's
    plural word, throws or hits; ``own_log(path)`` opens it: an ``AttemptLog`` that replaces its
    file, by default), or None for a study that logs no attempts (its measuring function is given
    a log that only counts). The own log grows as a temporary beside it and is renamed into place
    with the PNG and the JSON, so an interrupted or failed run leaves the old figure whole; the
    attempts of an interrupted run are kept in OUT/NAME.KIND.interrupted.jsonl.xz. A ``--log`` of
    one's own is appended to as the attempts land. ``stored(data)``, where given, is the JSON as
    written when the figure's own log is (not with ``--log``): the data without what the log
    holds, which the script's reader puts back. ``--quick`` coarsens the scenario as its spec's
    ``quick_scenario`` does (the throw's: a 0.1 ms plant step; None: leaves it)."""
    spec = spec_of(task)

    def body() -> int:
        args = parser.parse_args(argv)
        files = RunFiles()
        scenario_input(files, args.scenario, task=spec.name)
        scenario = load_for(spec, args.scenario)
        if getattr(args, "quick", False) and spec.quick_scenario is not None:
            spec.quick_scenario(scenario)
        try:
            if commands is not None:
                _check_commands(spec, scenario, commands, prog)
            if check is not None:
                check(args, scenario)
        except ValueError as e:
            raise UsageError(str(e)) from None
        figure = name(args) if callable(name) else name
        out = pathlib.Path(args.out)
        files.folder(out, "--out")
        png, js = out / f"{figure}.png", figure_json_path(out, figure)
        files.output(png, "--out")
        files.output(js, "--out")
        user_log = getattr(args, "log", None)
        own = None
        if user_log:
            user_log = files.log(user_log, "--log")
        elif log is not None:
            kind = spec.attempt[1] if log == "attempts" else log  # the task's word: throws, hits
            own = files.output(figure_log_path(out, figure, kind), "--out")
        # One run at a time writes this figure's files into OUT.
        with open_workers(args) as pool, folder_lock(out, figure):
            args.pool = pool
            targets = (png, js) + ((own,) if own is not None else ())
            with writing(*targets) as temps:  # all of them, or none
                data, attempts = _measured(args, scenario, measure, figure, spec, user_log, own,
                                           temps[2] if own is not None else None, own_log)
                if (made(data) if made is not None else attempts) == 0:  # an empty figure
                    raise UsageError(f"{figure}: the run made no {spec.attempt[0]}: "
                                     "no figure written")
                lean = stored is not None and not user_log  # the log beside it holds the rest
                payload = json_file_bytes(stored(data) if lean else data, js)  # before either
                plot(data, temps[0])
                temps[1].write_bytes(payload)
        print(f"wrote {png}\nwrote {js}")
        print(summary(data))
        return 0

    return run_program(body, prog=prog)


def _check_commands(spec, scenario, supported: tuple[int, ...], prog: str) -> None:
    """ValueError unless the study supports the scenario's m (its spec's ``commands``)."""
    m = spec.commands(scenario) if spec.commands is not None else None
    if m is not None and m not in supported:
        only = " or ".join(f"m = {k}" for k in supported)
        raise ValueError(f"{prog} studies the {only} task, and this scenario has m = {m}")


def _measured(args, scenario, measure, figure: str, spec, user_log, own, own_temp, own_log):
    """measure(args, scenario, log) with its log open: ``--log`` appended to, or the figure's
    own written to own_temp (kept at OUT/NAME.KIND.interrupted.jsonl.xz if the run is
    interrupted), or none; (its data, the attempts written)."""
    if user_log:
        opened = AttemptLog(user_log)
    elif own is not None:
        opened = (own_log or (lambda path: AttemptLog(path, replace=True)))(own_temp)
    else:
        opened = contextlib.nullcontext(None)
    try:
        # a bar only for a study that offers --quiet (the others print as they go)
        bar = hasattr(args, "quiet") and progress_wanted(args)
        with opened as attempt_log, \
                ProgressLog(attempt_log, desc=figure, unit=spec.attempt[0], enabled=bar) as counted:
            try:
                return measure(args, scenario, counted), counted.throws
            except ValueError as e:
                raise UsageError(str(e)) from None
    except KeyboardInterrupt:
        if own is not None and os.path.getsize(own_temp) > 0:
            kept = own.with_name(own.name.replace(".jsonl.xz", ".interrupted.jsonl.xz"))
            with contextlib.suppress(OSError):
                os.replace(own_temp, kept)
                print(f"{figure}: interrupted: its {spec.attempt[1]} so far are in {kept}",
                      file=sys.stderr)
        raise


