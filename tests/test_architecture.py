"""The package's rooms and the one way their imports point (../shared/STYLE.md).

An ``ast`` walk over every module of ``pipeline/`` (imports inside functions
included) checks that each room imports only the rooms and third-party
libraries it is allowed to.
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
    "execution": {"execution", "model", "metrics", "study", "storage"},
    "report": {"report", "storage", "study"},
    "study": {"study", "model.parameters"},
    "metrics": {"metrics", "model"},
    "storage": {"storage"},
    "model": {"model"},
    "errors": set(),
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
    "pandas": {"storage", "report"},
    "yaml": {"study", "report"},
    "tqdm": {"execution"},
}


def _modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def _room(path: Path) -> str | None:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    if parts[0] in ALLOWED_ROOMS:
        return parts[0]
    return None  # pipeline/__init__.py and __main__.py: the package's front door


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "pipeline":
                names.extend(f"pipeline.{alias.name}" for alias in node.names)
            else:
                names.append(node.module)
    return names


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
    for module in _imports(path):
        if not module.startswith("pipeline.") or module == "pipeline.errors":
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


def test_model_needs_only_numpy_scipy_numba_and_the_standard_library() -> None:
    """The model room imports nothing outside numpy, scipy, numba, the stdlib and itself."""
    import sys

    stdlib = sys.stdlib_module_names
    for path in (PACKAGE / "model").rglob("*.py"):
        for module in _imports(path):
            top = module.split(".")[0]
            assert top in stdlib or top in {"numpy", "scipy", "numba", "pipeline"}, (
                f"{path.name} imports {module}"
            )
