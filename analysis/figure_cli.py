"""What the figure scripts share: their common options, error handling and outputs.

Each script writes NAME.png and NAME.json (every plotted number) into --out and prints the
paths and a one-line summary of what it measured. Every throw it makes is appended, as it
lands, to NAME.throws.jsonl (or --log), so nothing is lost if it is interrupted. Bad input
is one line on stderr, exit 2.
"""

from __future__ import annotations

import json
import pathlib
import sys
from typing import Callable

from diagrams.cli import OneLineParser, UsageError, finite_or_none, positive_int
from diagrams.cli import seed as seed_type  # not to shadow the local name `seed`
from diagrams.scenario import ScenarioError
from diagrams.throw import throw_log

__all__ = ["figure_parser", "finite_or_none", "positive_int", "provenance", "run_figure"]


def figure_parser(prog: str, description: str, *, seed_help: str = "camera seed of the first throw"):
    """A parser with --out, --scenario, --seed and --quick; scripts add their own options."""
    p = OneLineParser(prog=prog, description=description)
    p.add_argument("--out", default="out", help="output folder (default out/)")
    p.add_argument("--scenario", default=None,
                   help="scenario YAML file, or a name in diagrams/scenarios/")
    p.add_argument("--seed", type=seed_type, default=0, help=seed_help)
    p.add_argument("--quick", action="store_true", help="a coarse time step and fewer throws")
    p.add_argument("--log", default=None,
                   help="append every throw as a JSON line (default OUT/NAME.throws.jsonl)")
    return p


def provenance(args, scenario) -> dict:
    """What every figure's JSON records about the run that made it."""
    return dict(scenario=scenario.name, scenario_arg=args.scenario, seed=args.seed,
                quick=args.quick, time_step_s=scenario.simulation.time_step)


def run_figure(argv, *, prog: str, parser, name: str, run: Callable, plot: Callable,
               summary: Callable[[dict], str]) -> int:
    """Parses argv, measures (run), plots and writes NAME.png and NAME.json, prints a summary."""
    try:
        args = parser.parse_args(argv)
        out = pathlib.Path(args.out)
        with throw_log(args.log or out / f"{name}.throws.jsonl"):
            data = run(args)
        out.mkdir(parents=True, exist_ok=True)
        png, js = out / f"{name}.png", out / f"{name}.json"
        plot(data, png)
        js.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    except (UsageError, ScenarioError, ValueError, OSError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {png}\nwrote {js}")
    print(summary(data))
    return 0
