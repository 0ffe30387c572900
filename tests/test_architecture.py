"""The package's rooms and the one way their imports point (docs/architecture.md).

An ``ast`` walk over every module of ``pipeline/`` (imports inside functions
included) checks that each room imports only the rooms and third-party
libraries it is allowed to, except for the constants of :data:`SHARED_NAMES`:
a room may import a *name* another room owns instead of keeping a copy. It checks
files as well: no import circle between two modules (the strongly connected components
of the module import graph) and no import of another module's private name.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "pipeline"

#: room → the package rooms it may import ("model.parameters" is a single module).
ALLOWED_ROOMS: dict[str, set[str]] = {
    "cli": {"cli", "api", "study", "execution", "report"},
    "api": {"api", "study", "execution", "storage", "report", "model"},
    "execution": {"execution", "model", "metrics", "study", "storage", "processes"},
    "report": {"report", "storage", "study", "processes"},
    "study": {"study", "model.parameters"},
    "metrics": {"metrics", "model"},
    "storage": {"storage"},
    "model": {"model"},
    "errors": set(),
    "processes": set(),
}

#: (importing room, owning module) → the constants it may import across the arrows. Only
#: names, never functions: one owner per constant, no untested copies.
SHARED_NAMES: dict[tuple[str, str], set[str]] = {
    ("report", "pipeline.metrics"): {
        "REGIMES",
        "METRICS_VERSION",
        "METRIC_MEANINGS",
        "METRIC_THRESHOLDS",
    },
    ("report", "pipeline.model.parameters"): {"PARAMETERS", "RAD_S_TO_RPM"},
    ("storage", "pipeline.model.result"): {"TIMESERIES_NAMES"},
    ("study", "pipeline.metrics"): {
        "TEXT_METRICS",
        "BOOL_METRICS",
        "NUMERIC_METRICS",
        "REGIMES",
    },
}

#: third-party libraries that only some rooms may use.
RESTRICTED_LIBRARIES: dict[str, set[str]] = {
    "joblib": {"execution"},
    "dask": {"execution"},
    "distributed": {"execution"},
    "matplotlib": {"report"},
    "jinja2": {"report"},
    "numba": {"model"},
    "duckdb": {"storage"},
    "pyarrow": {"storage"},
    "pandas": {"storage", "report", "study"},  # study: objective.feasible/rank on summaries
    "yaml": {"study", "report"},
    "tqdm": {"execution"},
    "pint": {"study"},
}


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _room(path: Path) -> str | None:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    if parts[0] in ALLOWED_ROOMS:
        return parts[0]
    return None  # pipeline/__init__.py and __main__.py: the package's front door


def _imports_with_names(path: Path) -> list[tuple[str, set[str] | None]]:
    """``(module, names imported from it)``; None for ``import module`` (the whole module)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found: list[tuple[str, set[str] | None]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.extend((alias.name, None) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "pipeline":
                found.extend((f"pipeline.{alias.name}", None) for alias in node.names)
            else:
                found.append((node.module, {alias.name for alias in node.names}))
    return found


def _imports(path: Path) -> list[str]:
    return [module for module, _ in _imports_with_names(path)]


def _target_room(module: str) -> str:
    parts = module.split(".")[1:]
    if parts[:2] == ["model", "parameters"]:
        return "model.parameters"
    return parts[0] if parts else ""


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_room_imports_point_one_way(path: Path) -> None:
    """Every ``pipeline.*`` import of a room is in its allowed set (errors is open to all)."""
    room = _room(path)
    if room is None:
        return
    allowed = ALLOWED_ROOMS[room]
    bad = []
    for module, names in _imports_with_names(path):
        if not module.startswith("pipeline.") or module == "pipeline.errors":
            continue
        if names is not None and names <= SHARED_NAMES.get((room, module), set()):
            continue
        target = _target_room(module)
        if target in allowed or (target == "model" and "model" in allowed):
            continue
        if target == "model.parameters" and "model" in allowed:
            continue
        bad.append(module)
    assert not bad, f"{path.relative_to(PACKAGE)} ({room}) imports {bad}; allowed: {allowed}"


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_libraries_stay_in_their_rooms(path: Path) -> None:
    """joblib/dask only in execution, matplotlib/jinja2 only in report, numba only in model, …"""
    room = _room(path)
    bad = []
    for module in _imports(path):
        top = module.split(".")[0]
        if top in RESTRICTED_LIBRARIES and room not in RESTRICTED_LIBRARIES[top]:
            bad.append(module)
    assert not bad, f"{path.relative_to(PACKAGE)} ({room}) imports {bad}"


#: The computing rooms' whole third-party world (besides the standard library).
PURE_ROOMS: dict[str, set[str]] = {
    "model": {"numpy", "scipy", "numba"},
    "metrics": {"numpy", "scipy"},
}


@pytest.mark.parametrize("room", sorted(PURE_ROOMS))
def test_computing_rooms_need_only_numpy_scipy_and_the_standard_library(room: str) -> None:
    """model imports nothing outside numpy, scipy, numba, the stdlib and the package; metrics
    nothing outside numpy, scipy and the stdlib."""
    import sys

    allowed = PURE_ROOMS[room] | set(sys.stdlib_module_names) | {"pipeline"}
    for path in (PACKAGE / room).rglob("*.py"):
        for module in _imports(path):
            assert module.split(".")[0] in allowed, f"{path.name} imports {module}"


def test_shared_names_are_constants_and_used() -> None:
    """Each name of SHARED_NAMES is a module-level constant (tuple, dict, frozenset, int or
    float, not a callable) of its owner, and some module of the importing room imports it:
    the exceptions table holds no stale entries."""
    import importlib

    for (room, module), names in SHARED_NAMES.items():
        owner = importlib.import_module(module)
        for name in names:
            value = getattr(owner, name)
            constant = isinstance(value, tuple | dict | frozenset | int | float)
            assert not callable(value) and constant, name
        used: set[str] = set()
        for path in _modules():
            if _room(path) == room:
                for imported, imported_names in _imports_with_names(path):
                    if imported == module and imported_names:
                        used |= imported_names
        assert names <= used, f"{room} no longer imports {names - used} from {module}"


def test_a_function_across_the_arrows_is_still_refused(tmp_path: Path) -> None:
    """The exceptions are names only: ``from pipeline.metrics import compute_metrics`` in the
    report room is an import the walk reports as not allowed."""
    module = tmp_path / "fake.py"
    module.write_text("from pipeline.metrics import REGIMES, compute_metrics\n")
    (found,) = _imports_with_names(module)
    assert found == ("pipeline.metrics", {"REGIMES", "compute_metrics"})
    assert not found[1] <= SHARED_NAMES[("report", "pipeline.metrics")]


def test_architecture_doc_names_only_modules_that_exist() -> None:
    """Every module of docs/architecture.md's one-line map is a file of pipeline/, and every
    SHARED_NAMES constant appears in its table."""
    import re

    doc = (PACKAGE.parent / "docs" / "architecture.md").read_text(encoding="utf-8")
    listed = re.findall(r"^\| `([\w/]+\.py)` \|", doc, flags=re.MULTILINE)
    assert len(listed) > 50
    missing = [name for name in listed if not (PACKAGE / name).is_file()]
    assert not missing, f"docs/architecture.md lists modules that do not exist: {missing}"
    for names in SHARED_NAMES.values():
        for name in names:
            assert f"`{name}`" in doc, name


def _loaded_after(statements: str, modules: tuple[str, ...]) -> list[str]:
    """Which of ``modules`` a fresh interpreter has loaded after running ``statements``."""
    import subprocess
    import sys

    code = f"import sys; {statements}; print(','.join(m for m in {modules!r} if m in sys.modules))"
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    return [name for name in done.stdout.strip().split(",") if name]


def test_a_study_worker_loads_neither_pandas_nor_pyarrow() -> None:
    """What a worker imports to run a chunk stays light (pandas and pyarrow: ~0.5 s a start)."""
    statements = (
        "import pipeline.execution.records, pipeline.execution.point;"
        "from pipeline.storage import decimate;"
        "from pipeline.execution.pool import prepare_worker; prepare_worker()"
    )
    assert _loaded_after(statements, ("pandas", "pyarrow")) == []


def test_the_metrics_names_load_no_model_code() -> None:
    """A study file's validation and the report import the metrics for their names; the
    compiled reductions' driver (scipy, the kernels' cache folder: most of a second) is
    loaded at the first metric computed, not then."""
    statements = "import pipeline.metrics, pipeline.study"
    assert _loaded_after(statements, ("scipy", "numba", "pipeline.model.fast")) == []
    # the check sees a module that is loaded
    assert _loaded_after("import numba", ("numba",)) == ["numba"]


def test_the_api_and_the_report_physics_load_no_pandas() -> None:
    """``pipeline report`` forks its physics process (scipy, the linear overlay) right after
    importing the API, so the API must not pull pandas in first (0.5–0.8 s before the fork),
    and the overlay reads the summary without it."""
    statements = "import pipeline.cli, pipeline.api, pipeline.execution.linear_maps"
    assert _loaded_after(statements, ("pandas", "matplotlib")) == []


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _module_graph() -> dict[str, set[str]]:
    """Each module of ``pipeline/`` → the modules of ``pipeline/`` it imports.

    Every import statement counts, wherever it stands (inside a function, under
    ``if TYPE_CHECKING:``): ``from a import b`` is an import of the module ``a.b`` where
    that is a module, else of ``a``; ``import a.b`` of ``a.b``.
    """
    modules = {_module_name(p): p for p in _modules()}
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [
                    f"{node.module}.{a.name}"
                    if f"{node.module}.{a.name}" in modules
                    else node.module
                    for a in node.names
                ]
            else:
                continue
            graph[name] |= {t for t in targets if t in modules and t != name}
    return graph


def _circles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components of ``graph`` with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[frozenset[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = {stack.pop()}
            while v not in component:
                component.add(stack.pop())
            if len(component) > 1:
                found.append(frozenset(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


#: Import circles the house-core branch removes (its execution/ and study/ changes); the
#: lead deletes this set when merging that branch. Nothing else may join it.
def test_no_import_circle_between_modules() -> None:
    """No two modules of ``pipeline/`` import each other, directly or round a longer circle
    (strongly connected components of the module import graph, lazy imports included)."""
    circles = list(_circles(_module_graph()))
    assert not circles, [sorted(c) for c in circles]


def test_the_circle_check_finds_a_circle() -> None:
    """The check sees a lazy import closing a circle, and a longer circle as one component."""
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _circles(graph) == [frozenset({"a", "b", "c"})]
    assert _circles({"a": {"b"}, "b": set()}) == []


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def test_no_module_imports_another_modules_private_name() -> None:
    """A ``_name`` is its module's own: no ``from pipeline.x import _name`` and no
    ``module._name`` on an imported module of the package. A private module
    (``study/_problem.py``) is imported only from its own package."""
    bad = []
    for path in _modules():
        here = _module_name(path)
        package = here if path.name == "__init__.py" else here.rpartition(".")[0]
        modules: set[str] = set()  # local names bound to a module of the package
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                if not node.module.startswith("pipeline"):
                    continue
                for alias in node.names:
                    if _private(alias.name):
                        bad.append(f"{here}: from {node.module} import {alias.name}")
                    modules.add(alias.asname or alias.name)
                owner = node.module
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("pipeline") and alias.asname:
                        modules.add(alias.asname)
                owner = next((a.name for a in node.names if a.name.startswith("pipeline")), "")
            else:
                continue
            parts = owner.split(".")
            for k, part in enumerate(parts):
                if _private(part) and not package.startswith(".".join(parts[:k])):
                    bad.append(f"{here}: imports the private module {owner}")
        for node in ast.walk(tree):
            if (
                isinstance(node, ast.Attribute)
                and isinstance(node.value, ast.Name)
                and node.value.id in modules
                and _private(node.attr)
            ):
                bad.append(f"{here}: {node.value.id}.{node.attr}")
    assert not bad, bad
