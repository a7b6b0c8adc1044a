"""The layout: imports run one way (systems, sdf ← diagrams ← analysis), every module
imports alone, nothing execs a file by path, and a non-editable install runs the robot."""

from __future__ import annotations

import ast
import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PACKAGES = ("sdf", "systems", "diagrams", "analysis")
# What each package may import from the project.
ALLOWED = {"sdf": {"sdf"}, "systems": {"systems"}, "diagrams": {"diagrams", "systems", "sdf"},
           "analysis": {"analysis", "diagrams", "systems", "sdf"}}
# Inside diagrams/, the shared modules in the order of their layers: a module imports only those
# before it. The task packages (diagrams/<task>/) sit above them all.
SHARED_ORDER = ["seeds", "scenario_files", "logs", "replay_page", "registry", "cli", "outputs",
                "graphviz", "learn", "session_loop", "batch", "gym_env", "peers", "rl"]


def modules() -> list[str]:
    names = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def module_path(module: str) -> pathlib.Path:
    """The file of a project module (a package's __init__.py)."""
    base = ROOT.joinpath(*module.split("."))
    return base / "__init__.py" if base.is_dir() else base.with_suffix(".py")


def project_imports(module: str) -> set[str]:
    """Every project module that module imports, anywhere in it (functions included)."""
    path = module_path(module)
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        for name in targets:
            if name.split(".")[0] in PACKAGES and name in set(modules()):
                found.add(name)
    found.discard(module)
    return found


def test_each_package_imports_only_the_layers_below_it():
    for module in modules():
        package = module.split(".")[0]
        for imported in project_imports(module):
            assert imported.split(".")[0] in ALLOWED[package], f"{module} imports {imported}"


def task_packages() -> list[str]:
    return sorted(p.name for p in (ROOT / "diagrams").iterdir()
                  if p.is_dir() and (p / "__init__.py").exists())


def test_shared_diagrams_modules_import_only_earlier_layers():
    for i, stem in enumerate(SHARED_ORDER):
        module = f"diagrams.{stem}"
        earlier = {f"diagrams.{s}" for s in SHARED_ORDER[:i]}
        mine = {m for m in project_imports(module) if m.startswith("diagrams.")}
        assert mine <= earlier, f"{module} imports {mine - earlier}"
    shared = {m for m in modules() if m.startswith("diagrams.") and m.count(".") == 1
              and m.split(".")[1] not in task_packages()}
    assert shared == {f"diagrams.{s}" for s in SHARED_ORDER}, "a new shared module needs its place above"


def test_task_packages_import_no_other_task_package():
    tasks = task_packages()
    for task in tasks:
        for module in (m for m in modules() if m.startswith(f"diagrams.{task}.") or m == f"diagrams.{task}"):
            for other in tasks:
                if other != task:
                    assert not any(i.startswith(f"diagrams.{other}") for i in project_imports(module)), \
                        f"{module} imports the {other} task"


def test_there_is_no_import_cycle():
    graph = {m: project_imports(m) for m in modules()}
    state: dict[str, int] = {}

    def visit(m, path):
        if state.get(m) == 1:
            pytest.fail(" → ".join(path + [m]))
        if state.get(m) == 2:
            return
        state[m] = 1
        for n in sorted(graph[m]):
            visit(n, path + [m])
        state[m] = 2

    for m in graph:
        visit(m, [])


def test_nothing_execs_a_file_by_path():
    for module in modules():
        text = module_path(module).read_text()
        # importlib.metadata (reading an installed package's version) is allowed.
        for marker in ("importlib.util", "spec_from_file_location", "exec_module", "exec("):
            assert marker not in text, f"{module}: {marker}"


def third_party_imports() -> set[str]:
    """The modules outside the project (and outside the standard library) that the project's
    modules import at their top level (not inside functions: those load lazily)."""
    found = set()
    for module in modules():
        path = module_path(module)
        for node in ast.parse(path.read_text(), str(path)).body:
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            found |= {n for n in names if n.split(".")[0] not in PACKAGES + ("__future__",)
                      and n.split(".")[0] not in sys.stdlib_module_names}
    return found


# One interpreter imports the third-party libraries once (pydrake, numpy, matplotlib: most of
# an import's second), and forks a child per project module, which imports that module alone:
# no project module is loaded before it (checked), so each child's import is the module's own,
# as in a fresh interpreter, and reports what it loaded of the layers above its own.
FORK_IMPORTS = """
import importlib, json, os, sys
spec = json.loads(sys.argv[1])
for name in spec["preload"]:
    try:
        importlib.import_module(name)
    except ImportError:
        pass
early = sorted(k for k in sys.modules if k.split(".")[0] in spec["packages"])
if early:
    print(json.dumps({"(before any module)": "loaded " + ", ".join(early)}))
    sys.exit(0)
failures = {}
for m in spec["order"]:
    r, w = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        try:
            importlib.import_module(m)
            bad = spec["bad"].get(m.split(".")[0], [])
            loaded = sorted(k for k in sys.modules if k.split(".")[0] in bad)
            message = "loaded " + ", ".join(loaded) if loaded else ""
        except BaseException as e:
            message = f"{type(e).__name__}: {e}"
        os.write(w, message.encode())
        os._exit(0)
    os.close(w)
    with os.fdopen(r, "rb") as f:
        message = f.read().decode()
    _, status = os.waitpid(pid, 0)
    if status and not message:
        message = f"the import ended with wait status {status}"
    if message:
        failures[m] = message
print(json.dumps(failures))
"""


def test_every_module_imports_alone_in_a_fresh_interpreter_in_dependency_order():
    graph = {m: project_imports(m) for m in modules()}
    order, seen = [], set()

    def visit(m):
        if m not in seen:
            seen.add(m)
            for n in sorted(graph[m]):
                visit(n)
            order.append(m)

    for m in sorted(graph):
        visit(m)
    bad = {"sdf": ["systems", "diagrams", "analysis"], "systems": ["diagrams", "analysis"],
           "diagrams": ["analysis"]}
    spec = dict(order=order, preload=sorted(third_party_imports()), packages=list(PACKAGES),
                bad=bad)
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(ROOT))
    run = subprocess.run([sys.executable, "-c", FORK_IMPORTS, json.dumps(spec)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    failures = json.loads(run.stdout.strip().splitlines()[-1])
    assert not failures, failures


def test_a_non_editable_install_runs_a_throw_from_another_folder(tmp_path):
    source = tmp_path / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    for package in PACKAGES:
        shutil.copytree(ROOT / package, source / package,
                        ignore=shutil.ignore_patterns("__pycache__"))
    site = tmp_path / "site"
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site),
         str(source)], capture_output=True, text=True, timeout=600)
    assert install.returncode == 0, install.stderr[-2000:]
    assert (site / "sdf" / "arm.sdf").exists() and (site / "diagrams" / "scenarios" / "paper.yaml").exists()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = dict(os.environ, PYTHONPATH=str(site), MPLBACKEND="Agg")
    where = subprocess.run([sys.executable, "-c", "import diagrams, sdf; print(diagrams.__file__);"
                            " print(sdf.__file__)"], cwd=elsewhere, env=env,
                           capture_output=True, text=True)
    assert all(line.startswith(str(site)) for line in where.stdout.split()), where.stdout
    run = subprocess.run([sys.executable, "-m", "diagrams.throw", "--json", "--duration-ms", "150"],
                         cwd=elsewhere, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert result["status"] == "hit" and result["command_ms"] == 150.0


# The kinds apart: the task models Ŝ and the learners are Drake-free (numpy only), so a user can
# reuse them on a task of their own without Drake; the LeafSystems sit in systems/ itself.
DRAKE_FREE = ("systems.models", "systems.learners")


def test_the_models_and_the_learners_import_no_pydrake():
    free = [m for m in modules() if m.startswith(DRAKE_FREE)]
    assert {"systems.models.ballistic_model", "systems.learners.sessions",
            "systems.learners.protocols", "systems.learners.memo"} <= set(free)
    for module in free:
        tree = ast.parse(module_path(module).read_text())
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            assert not any(n.split(".")[0] == "pydrake" for n in names), f"{module} imports {names}"
        # and nothing it imports from the project is on the Drake side
        assert all(m.startswith(DRAKE_FREE) for m in project_imports(module)), module


def test_the_leaf_systems_stand_apart_from_the_drake_free_kinds():
    leaf = [m for m in modules() if m.startswith("systems.") and not m.startswith(DRAKE_FREE)]
    assert "systems.throw.controller" in leaf and "systems.throw.release_detector" in leaf
    for module in leaf:
        # shared LeafSystems sit in systems/ itself, a task's in systems/<task>/
        parts = module.split(".")
        assert len(parts) == 2 or (len(parts) == 3 and parts[1] in task_packages()), \
            f"{module}: a LeafSystem module sits in systems/ or systems/<task>/"


# The shared modules: diagrams/ outside its task packages, systems/ outside its task packages
# and the models, and the task-neutral analysis helpers. None names a task.
TASK_NAMES = {"ThrowTask", "JuggleTask", "throw", "juggle"}
NAMED_TASK_ALLOWLIST: set[tuple[str, str]] = set()  # (module, name): none


def shared_modules() -> list[str]:
    tasks = set(task_packages())
    shared = []
    for m in modules():
        parts = m.split(".")
        if parts[0] in ("diagrams", "systems") and len(parts) > 1 and parts[1] in tasks:
            continue
        if parts[0] == "systems" and len(parts) > 1 and parts[1] == "models":
            continue  # the tasks' models Ŝ, each named for its task
        if parts[0] in ("diagrams", "systems") or m in ("analysis.shared.runner", "analysis.shared.measures"):
            shared.append(m)
    return shared


def names_a_task(module: str) -> set[str]:
    """The identifiers, imported modules and string constants of a module that name a task."""
    tree = ast.parse(module_path(module).read_text())
    task_modules = tuple(f"{root}.{t}" for root in ("diagrams", "systems") for t in task_packages())
    found = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Name):
            names = [node.id]
        elif isinstance(node, ast.Attribute):
            names = [node.attr]
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            names = [node.name]
        elif isinstance(node, ast.arg):
            names = [node.arg]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            names = [node.value] if node.value in TASK_NAMES else []
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names if a.name.startswith(task_modules)]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] if node.module.startswith(task_modules) else []
            names += [a.name for a in node.names]
        found |= {n for n in names if n in TASK_NAMES or n.startswith(task_modules)}
    return {n for n in found if (module, n) not in NAMED_TASK_ALLOWLIST}


def test_shared_modules_import_no_task_package_and_name_no_task():
    shared = shared_modules()
    assert {"diagrams.batch", "diagrams.learn", "diagrams.registry", "systems.learners.sessions",
            "analysis.shared.runner"} <= set(shared)
    named = {m: sorted(names_a_task(m)) for m in shared}
    assert not {m: n for m, n in named.items() if n}, named


def test_every_task_package_has_the_same_core_modules():
    core = {"__init__", "__main__", "scenario", "diagram", "task", "results", "replay", "program"}
    for task in task_packages():
        have = {p.stem for p in (ROOT / "diagrams" / task).glob("*.py")}
        assert core <= have, f"diagrams/{task}/ lacks {sorted(core - have)}"


def test_no_test_module_imports_another():
    # helpers are tests/helpers.py (a module) and conftest.py's fixtures; a test file is a leaf
    for path in sorted((ROOT / "tests").rglob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                last = name.split(".")[-1]
                assert not last.startswith("test_") and last != "conftest", f"{path.name} imports {name}"


def test_tests_are_grouped_by_task_and_core():
    groups = {p.name for p in (ROOT / "tests").iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert {"core", "throw", "juggle"} <= groups
    assert not list((ROOT / "tests").glob("test_*.py")), "a test file belongs in tests/core/ or a task's"


# What a program may not call to write a file itself: every output goes through the one output
# policy (diagrams.outputs: RunFiles, writing, write_text; diagrams.logs' logs; run_figure).
WRITES = {"write_text", "write_bytes", "savefig", "symlink_to", "touch", "to_csv"}  # any object's
WRITES_OF = {"os": {"replace", "rename", "symlink", "link"}, "shutil": {"copy", "copyfile", "copy2", "move"},
             "json": {"dump"}, "pickle": {"dump"}, "np": {"save", "savez", "savetxt"}}


def programs() -> list[str]:
    out = [m for m in modules() if m.startswith("diagrams.") and m.endswith(".program")]
    out += [m for m in modules() if m.startswith("analysis.") and m.count(".") == 1
            and "def main(" in module_path(m).read_text()]
    return out


def test_no_program_writes_an_output_but_through_the_output_policy():
    found = {}
    assert {"diagrams.throw.program", "diagrams.juggle.program", "analysis.figure5",
            "analysis.juggle_hits"} <= set(programs())
    for module in programs():
        for node in ast.walk(ast.parse(module_path(module).read_text())):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            if isinstance(f, ast.Attribute) and (f.attr in WRITES or (
                    isinstance(f.value, ast.Name) and f.attr in WRITES_OF.get(f.value.id, ()))):
                found.setdefault(module, []).append(f"{f.attr} (line {node.lineno})")
            if isinstance(f, ast.Name) and f.id == "open":
                mode = node.args[1] if len(node.args) > 1 else next(
                    (k.value for k in node.keywords if k.arg == "mode"), None)
                if isinstance(mode, ast.Constant) and set(str(mode.value)) & set("wax+"):
                    found.setdefault(module, []).append(f"open(..., {mode.value!r}) (line {node.lineno})")
    assert not found, found
