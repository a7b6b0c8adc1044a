"""The scenario-file policy every task's scenario family shares: a file (or NAME in
diagrams/scenarios/) or YAML text, read as UTF-8, at most MAX_FILE_BYTES, no special file, no
repeated key, loaded over the family's default by Drake's typed loader and validated; every
error is one ScenarioError line."""

import math
import pathlib
import re
import stat

import yaml
from pydrake.common.yaml import yaml_load_typed

SCENARIO_DIR = pathlib.Path(__file__).with_name("scenarios")


MAX_FILE_BYTES = 1_000_000  # a scenario is a few hundred bytes; refuse anything over 1 MB


class ScenarioError(ValueError):
    """A scenario file that cannot be read or holds invalid values."""


class NoDuplicatesLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a mapping that repeats a key."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise ScenarioError(f"duplicate key {key!r} (line {key_node.start_mark.line + 1})")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _check_text(text: str) -> None:
    """Refuses duplicate keys (PyYAML and Drake would keep the last one silently)."""
    try:
        yaml.load(text, Loader=NoDuplicatesLoader)
    except ScenarioError:
        raise
    except yaml.YAMLError as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ScenarioError(first) from None


class Yaml12Loader(yaml.SafeLoader):
    """PyYAML's safe loader reading floats as YAML 1.2 (and Drake) do: 1e-5 is a number."""


Yaml12Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float", re.compile(r"""^(?:[-+]?[0-9][0-9_]*
    (?:\.[0-9_]*(?:[eE][-+]?[0-9]+)?|[eE][-+]?[0-9]+)
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def is_bare_name(name_or_path: str | pathlib.Path) -> bool:
    """A bare scenario name (``paper``, ``juggle``): no folder and no suffix. It always means the
    package's file, whatever the working folder holds (``./paper`` is the path)."""
    text = str(name_or_path)
    return bool(text) and "/" not in text and "\\" not in text and not pathlib.Path(text).suffix \
        and text not in (".", "..")


def scenario_path(name_or_path: str | pathlib.Path) -> pathlib.Path:
    """The file a scenario name or path means: NAME.yaml in diagrams/scenarios/ for a bare name,
    else the path as given."""
    if is_bare_name(name_or_path):
        return SCENARIO_DIR / f"{name_or_path}.yaml"
    return pathlib.Path(name_or_path)


def _read(path: pathlib.Path) -> str:
    try:
        st = path.stat()  # decided from stat alone: a FIFO or a device is never opened
        size = st.st_size
        if stat.S_ISDIR(st.st_mode):
            raise ScenarioError(f"scenario {path} is a folder, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise ScenarioError(f"scenario {path} is not a regular file (a FIFO, a device or "
                                "a socket)")
        if size > MAX_FILE_BYTES:
            raise ScenarioError(f"scenario file {path} is {size} bytes; the limit is "
                                f"{MAX_FILE_BYTES} bytes")
        with open(path, "rb") as f:
            raw = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        if path.parent == SCENARIO_DIR and pathlib.Path(path.stem).exists():
            raise ScenarioError(f"no scenario named {path.stem} in {SCENARIO_DIR}; for the file "
                                f"in this folder write ./{path.stem}") from None
        raise ScenarioError(f"scenario file not found: {path}") from None
    except OSError as e:
        raise ScenarioError(f"cannot read scenario file {path}: {e.strerror}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise ScenarioError(f"scenario file {path} is over the limit of {MAX_FILE_BYTES} bytes")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ScenarioError(f"invalid scenario file {path}: not UTF-8 text") from None


TASK_LINE = re.compile(r"^task:[ \t]*([^\s#]*)[ \t]*(#.*)?$", re.M)


def task_line(text: str, family: str | None, where: str = "scenario") -> str:
    """The text without its ``task: NAME`` line (a top-level line that says whose scenario the
    file is); a ScenarioError if NAME is not ``family``. A file without the line is anyone's."""
    found = list(TASK_LINE.finditer(text))
    if len(found) > 1:
        raise ScenarioError(f"{where} gives task: more than once")
    if not found:
        return text
    name = found[0].group(1).strip("'\"")
    if family is not None and name != family:
        raise ScenarioError(f"{where} is a {name} scenario (task: {name}), not a {family} scenario")
    return TASK_LINE.sub("", text, count=1)


def load_default(path: pathlib.Path, *, family: str, from_dict, validate):
    """A family's default scenario file, which gives every field: read under the file policy,
    its ``task:`` line the family's, built from its plain mapping by ``from_dict`` (a skeleton
    with every field; a field it lacks is a ScenarioError), then read again through Drake's
    typed loader, so that the default is type-checked too, and validated."""
    text = task_line(path.read_text(encoding="utf-8"), family, str(path))
    _check_text(text)
    try:
        skeleton = from_dict(yaml.load(text, Loader=NoDuplicatesLoader))
    except (KeyError, TypeError) as e:
        raise ScenarioError(f"{path} must give every field: {e}") from None
    return validate(yaml_load_typed(data=text, defaults=skeleton, allow_schema_with_no_yaml=False))


def load_typed(filename, *, data, default, kind, validate, mapped=lambda text: text, family=None):
    """One scenario family's loader: the file (or NAME in diagrams/scenarios/) or the YAML text,
    read under the file policy (UTF-8, at most MAX_FILE_BYTES, no special file, no repeated
    key), its ``task:`` line that of ``family`` if it has one (``task_line``), loaded over
    ``default()`` as a ``kind`` and validated; ``default()`` if neither is given. Every error
    is one ScenarioError line."""
    if filename is not None and data is not None:
        raise ValueError("give a scenario file or YAML text, not both")
    if filename is None and data is None:
        return default()
    where = "scenario text"
    if filename is not None:
        path = scenario_path(filename)
        where = f"scenario file {path}"
        data = _read(path)
    elif len(data.encode("utf-8")) > MAX_FILE_BYTES:
        raise ScenarioError(f"scenario text is over the limit of {MAX_FILE_BYTES} bytes")
    if not data.strip():
        raise ScenarioError(f"invalid {where}: it is empty")
    data = task_line(data, family, where)
    try:
        _check_text(data)
        scenario = yaml_load_typed(data=mapped(data), defaults=default())
    except ScenarioError as e:
        raise ScenarioError(f"invalid {where}: {e}") from None
    except Exception as e:  # yaml_load_typed raises RuntimeError/TypeError with a long message
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ScenarioError(f"invalid {where}: {first}") from None
    if not isinstance(scenario, kind):
        raise ScenarioError(f"invalid {where}: not a mapping of scenario fields")
    return validate(scenario)


# For another task's scenario family (diagrams/juggle_scenario.py): the same file policy.
def check_scenario_text(text: str) -> None:
    """ScenarioError for YAML text that does not parse or repeats a key."""
    _check_text(text)


def number_in(name: str, value, low: float, high: float, units: str = "") -> float:
    """value as a float if it is a number (not a bool) in [low, high], else a ScenarioError
    naming the field; NaN is refused, and ±inf unless the range reaches it."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{name} must be a number, got {value!r}")
    value = float(value)
    if math.isnan(value) or not (low <= value <= high) or (math.isinf(value) and not math.isinf(high)):
        shown = "inf" if math.isinf(high) else f"{high:g}"
        raise ScenarioError(f"{name} must be between {low:g} and {shown} {units}".rstrip()
                            + f", got {value!r}")
    return value


def check_name(name) -> None:
    """A scenario's name: a printable string of 1 to 100 characters, else a ScenarioError."""
    if not isinstance(name, str) or not name.strip() or len(name) > 100 or not name.isprintable():
        raise ScenarioError(f"name must be a printable string of 1 to 100 characters, got {name!r}")
