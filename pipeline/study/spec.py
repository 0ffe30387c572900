"""Study definitions: strict YAML → :class:`~pipeline.study.types.StudySpec`.

A study file (``studies/<name>.yaml``) has the top-level keys

- ``name`` (required): a slug ``[a-z0-9_-]+``; it names the results folder. It may
  differ from the file stem (a copy of a file can be run under its own name).
- ``description``: free text.
- ``base``: dotted parameter → one value, applied to every run.
- ``grid``: dotted parameter → axis (see :mod:`pipeline.study.expand` for the forms);
  the runs are the Cartesian product, in YAML order, the last axis varying fastest.
- ``zip``: axes of equal length that vary together; combined with ``grid`` as a product.
- ``sample``: a seeded Sobol or Latin-hypercube design (``method``, ``n``, ``seed``,
  ``ranges``); combined with the other points as a product.
- ``sensitivity``: a Sobol' sensitivity design (:mod:`pipeline.study.sensitivity`); alone.
- ``optimize``: an optimization (:mod:`pipeline.study.optimize`); grid, zip or sample
  beside it are its starting points.
- ``outputs``: ``timeseries`` (bool, default true), ``timeseries_dt_s`` (default 0.1).
- ``report``: ``maps``, a list of ``{x: axis, y: axis}`` over numeric varied parameters;
  ``objective``, what "best" means (see :mod:`pipeline.study.objective`).

Runs are ordered grid, then zip, then sample (the sample index varies fastest). A
parameter may be set in one section only. No axes at all means one run of ``base``.
Every run's :class:`~pipeline.model.parameters.ModelParams` is built here, so a bad
value fails before any run starts. Every problem is a one-line
:class:`~pipeline.errors.StudySpecError` naming the file, the key path and what is allowed.
Duplicate YAML keys are errors too (``yaml.safe_load`` would keep the last silently).
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pipeline.errors import StudySpecError
from pipeline.model.parameters import GROUPS, ParameterSpec
from pipeline.study._problem import SpecProblem, check_keys, mapping
from pipeline.study.budget import DEFAULT_RUN_MEMORY_GIB
from pipeline.study.expand import (
    Value,
    coerce,
    grid_points,
    number,
    parse_axis,
    parse_sample,
    product_points,
    sample_points,
    spec_for,
    zip_points,
)
from pipeline.study.kinds import KINDS, kind_of
from pipeline.study.nondim import resolve as resolve_nondim
from pipeline.study.nondim import with_columns as nondim_columns
from pipeline.study.objective import parse_objective
from pipeline.study.run import Expansion
from pipeline.study.types import MapSpec, StudySpec

#: Valid top-level keys of a study file, in the order they are documented.
#: The keys every study may have, then each kind's (:data:`~pipeline.study.kinds.KINDS`).
TOP_LEVEL_KEYS = (
    "name", "description", "base", "grid", "zip", "sample",
    *dict.fromkeys(kind.key for kind in reversed(KINDS.values()) if kind.key),
    "outputs", "report",
)  # fmt: skip
#: ``analysis:`` values: simulate every run, or only linearize it (pipeline.model.stability).
ANALYSES = ("simulation", "stability")
OUTPUT_KEYS = ("timeseries", "timeseries_dt_s")
REPORT_KEYS = ("maps", "objective", "units")
#: ``report.units``: the unit systems a report can be shown in.
REPORT_UNITS = ("si", "oilfield")
MAP_KEYS = ("x", "y")
DEFAULT_MAX_RUNS = 20_000
#: Longest error message; longer ones (a huge value quoted) are cut with an ellipsis.
MAX_MESSAGE_CHARS = 500
#: Values (YAML nodes) a study file may expand to once its aliases are replaced.
MAX_EXPANDED_NODES = 100_000
#: Largest study file [bytes], checked before it is parsed (a study of 20 000 runs needs
#: a few kB: axes are written as linspace, geomspace or logspace).
MAX_STUDY_FILE_BYTES = 1_000_000
#: Longest study name: it names the results folder and the report's files.
MAX_NAME_CHARS = 100

_SLUG = re.compile(r"[a-z0-9_][a-z0-9_-]*")  # no leading "-": it would read as an option
_DOTTED = re.compile(r"[a-z_]+\.[a-z0-9_]+")


def available_studies(studies_dir: Path = Path("studies")) -> tuple[str, ...]:
    """The study names (file stems) of ``studies_dir/*.yaml``, sorted."""
    return tuple(sorted(p.stem for p in Path(studies_dir).glob("*.yaml")))


def study_path(name_or_path: str | Path, studies_dir: Path = Path("studies")) -> Path:
    """The file of a study: a path as given, or ``studies_dir / f"{name}.yaml"`` for a bare name."""
    text = str(name_or_path)
    looks_like_path = isinstance(name_or_path, Path) or "/" in text or "\\" in text
    if looks_like_path or text.endswith((".yaml", ".yml")):
        path = Path(name_or_path)
        if path.is_file():
            return path
        if not looks_like_path and (Path(studies_dir) / text).is_file():
            return Path(studies_dir) / text
        raise StudySpecError(f"{path}: no such study file")
    path = Path(studies_dir) / f"{text}.yaml"
    if path.is_file():
        return path
    lower = Path(studies_dir) / f"{text.lower()}.yaml"
    if lower.is_file():  # study names are lower case: aarsnes_shor_wellB is aarsnes_shor_wellb
        return lower
    available = available_studies(studies_dir)
    close = difflib.get_close_matches(text, available, n=1)
    hint = f" (did you mean {close[0]}?)" if close else ""
    listed = ", ".join(available) if available else "none"
    raise StudySpecError(f"unknown study {text!r}{hint}; studies in {studies_dir}/: {listed}")


@dataclass(frozen=True)
class StudyFile:
    """A study file read once: its text, its YAML, and the name and kind it declares
    (enough to find its results and start its workers before its runs are expanded)."""

    path: Path | None
    text: str
    data: Mapping[object, object]
    name: str
    kind: str  #: a key of :data:`pipeline.study.kinds.KINDS`

    @property
    def label(self) -> str:
        return str(self.path) if self.path is not None else "<study>"


def read_study_file(name_or_path: str | Path, *, studies_dir: Path = Path("studies")) -> StudyFile:
    """Read a study file and check its top level (its keys, name and kind).

    Raises
    ------
    StudySpecError
        On a file that cannot be read, invalid YAML or a bad top level, in one line.
    """
    path = study_path(name_or_path, studies_dir)
    try:
        size = path.stat().st_size
        if size > MAX_STUDY_FILE_BYTES:
            raise StudySpecError(
                f"{path}: the study file is {size / 1e6:.1f} MB, more than the limit of "
                f"{MAX_STUDY_FILE_BYTES / 1e6:g} MB; write long axes as linspace, geomspace "
                "or logspace"
            )
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise StudySpecError(f"{path}: cannot read the study file: {error}") from None
    return study_file(text, path=path)


def study_file(text: str, *, path: Path | None = None) -> StudyFile:
    """The :class:`StudyFile` of the YAML ``text`` (``path`` only labels messages)."""
    label = str(path) if path is not None else "<study>"
    if len(text) > MAX_STUDY_FILE_BYTES:
        raise _one_line(f"{label}: the study text holds {len(text)} characters, more than the "
                        f"limit of {MAX_STUDY_FILE_BYTES}")  # fmt: skip
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise _one_line(f"{label}: line {line}: a NUL byte; a study file is text")
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = " ".join(str(p) for p in (error.context, error.problem) if p)
        start = error.context_mark
        if start is not None and mark is not None and start.line != mark.line:
            problem += f" (the construct started at line {start.line + 1})"
        raise _one_line(f"{label}: {where}invalid YAML: {problem}") from None
    except yaml.YAMLError as error:
        raise _one_line(f"{label}: invalid YAML: {error}") from None
    except (ValueError, RecursionError) as error:  # e.g. an integer of 10^5 digits
        raise _one_line(f"{label}: invalid YAML: {type(error).__name__}: {error}") from None
    try:
        if not isinstance(data, Mapping):
            raise SpecProblem(
                "top level", f"a study is a mapping with the keys {', '.join(TOP_LEVEL_KEYS)}"
            )
        check_keys(data, TOP_LEVEL_KEYS, "", what="top-level key")
        name = _name(data)
        _check_analysis(data)
        return StudyFile(path, text, data, name, kind_of(data))
    except SpecProblem as problem:
        raise _one_line(f"{label}: {problem.key}: {problem.detail}") from None


def expand_study(
    file: StudyFile,
    *,
    max_runs: int = DEFAULT_MAX_RUNS,
    max_run_memory_gib: float = DEFAULT_RUN_MEMORY_GIB,
) -> StudySpec:
    """Validate the sections of a study file read by :func:`read_study_file` and expand
    its runs (the limits as in :func:`load_study`)."""
    try:
        return _build(file, max_runs, max_run_memory_gib)
    except SpecProblem as problem:
        raise _one_line(f"{file.label}: {problem.key}: {problem.detail}") from None


def load_study(
    name_or_path: str | Path,
    *,
    studies_dir: Path = Path("studies"),
    max_runs: int = DEFAULT_MAX_RUNS,
    max_run_memory_gib: float = DEFAULT_RUN_MEMORY_GIB,
) -> StudySpec:
    """Read, validate and expand a study file.

    Parameters
    ----------
    name_or_path
        A bare study name (``freq_sweep`` → ``studies_dir / "freq_sweep.yaml"``) or a path.
    studies_dir
        Where bare names are looked up.
    max_runs
        A study with more runs is refused (the CLI's ``--max-runs``).
    max_run_memory_gib
        A run whose outputs would need more memory is refused (``--max-run-memory``).

    Raises
    ------
    StudySpecError
        On any problem, with the file, the key path and what is allowed in one line.
    """
    file = read_study_file(name_or_path, studies_dir=studies_dir)
    return expand_study(file, max_runs=max_runs, max_run_memory_gib=max_run_memory_gib)


def parse_study(
    text: str,
    *,
    path: Path | None = None,
    max_runs: int = DEFAULT_MAX_RUNS,
    max_run_memory_gib: float = DEFAULT_RUN_MEMORY_GIB,
) -> StudySpec:
    """Validate and expand the YAML ``text`` of a study (``path`` only labels messages)."""
    file = study_file(text, path=path)
    return expand_study(file, max_runs=max_runs, max_run_memory_gib=max_run_memory_gib)


def _one_line(message: str) -> StudySpecError:
    text = " ".join(message.split())
    if len(text) > MAX_MESSAGE_CHARS:  # a value pasted into a message stays readable
        text = text[: MAX_MESSAGE_CHARS - 1] + "…"
    return StudySpecError(text)


def _expanded_size(node: yaml.Node, sizes: dict[int, int]) -> int:
    """Nodes ``node`` stands for once every alias is expanded (memoized: linear time)."""
    known = sizes.get(id(node))
    if known is not None:
        return known
    sizes[id(node)] = MAX_EXPANDED_NODES + 1  # a node that contains itself expands forever
    size = 1
    if isinstance(node, yaml.SequenceNode):
        size += sum(_expanded_size(child, sizes) for child in node.value)
    elif isinstance(node, yaml.MappingNode):
        size += sum(_expanded_size(k, sizes) + _expanded_size(v, sizes) for k, v in node.value)
    sizes[id(node)] = min(size, MAX_EXPANDED_NODES + 1)
    return sizes[id(node)]


class _UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that refuses repeated keys, merge keys and alias bombs."""

    def compose_document(self) -> Any:
        node = super().compose_document()
        if node is not None and _expanded_size(node, {}) > MAX_EXPANDED_NODES:
            raise yaml.constructor.ConstructorError(
                None,
                None,
                f"the document holds more than {MAX_EXPANDED_NODES} values (aliases counted "
                "as what they stand for); a study needs far fewer: write long "
                "axes as linspace, geomspace or logspace",
                node.start_mark,
            )
        return node

    def construct_mapping(self, node: Any, deep: bool = False) -> dict[Any, Any]:
        seen: set[object] = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    "merge keys (<<) are not supported in study files: write the keys out "
                    "(base: applies to every run already)",
                    key_node.start_mark,
                )
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
                seen.add(key)
            except TypeError:  # an unhashable key: the base class reports it
                continue
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
        return super().construct_mapping(node, deep=deep)


def _parameter(name: object, value: object, key: str) -> ParameterSpec:
    if str(name) in GROUPS and isinstance(value, Mapping):
        example = f"{name}.{next(iter(value), 'field')}"
        raise SpecProblem(key, f"parameters are written with dotted names, such as {example}")
    return spec_for(name, key)


class _Places:
    """Which section sets each parameter, so that none is set twice."""

    def __init__(self) -> None:
        self.key_of: dict[str, str] = {}

    def claim(self, name: str, key: str) -> None:
        if name in self.key_of:
            raise SpecProblem(
                key,
                f"`{name}` is already set at {self.key_of[name]}; a parameter may appear in "
                "only one of base, grid, zip, sample",
            )
        self.key_of[name] = key


def _build(file: StudyFile, max_runs: int, max_run_memory_gib: float) -> StudySpec:
    name, kind = file.name, file.kind
    data = resolve_nondim(file.data, max_runs)  # nondim.* keys → parameters
    nondim_used = data is not file.data
    description = data.get("description", "")
    if description is None:
        description = ""
    if not isinstance(description, str):
        raise SpecProblem("description", f"expected text, got {description!r}")

    places = _Places()
    base: dict[str, Value] = {}
    for pname, raw in mapping(data.get("base"), "base").items():
        key = f"base.{pname}"
        spec = _parameter(pname, raw, key)
        if isinstance(raw, list | Mapping) and spec.type is not tuple:  # tuple: sections
            raise SpecProblem(key, "base takes one value per parameter; put axes in grid: or zip:")
        places.claim(spec.name, key)
        base[spec.name] = coerce(spec, raw, key)

    grid = _axes(data, "grid", places, max_runs)
    for pname, values in grid.items():
        seen: set[Value] = set()
        for i, value in enumerate(values):
            if value in seen:
                raise SpecProblem(f"grid.{pname}[{i}]", f"value {value!r} appears more than once")
            seen.add(value)
    zipped = _axes(data, "zip", places, max_runs)
    lengths = {pname: len(values) for pname, values in zipped.items()}
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{p}: {n}" for p, n in lengths.items())
        raise SpecProblem("zip", f"zip axes must have equal lengths, got {listed}")
    design = None
    if data.get("sample") is not None:
        design = parse_sample(data["sample"], "sample", max_runs)
        for pname in design.ranges:
            places.claim(pname, f"sample.ranges.{pname}")

    sizes = [len(v) for v in grid.values()]
    sizes += [next(iter(lengths.values()))] if zipped else []
    sizes += [design.n] if design else []
    total = math.prod(sizes)
    if total > max_runs:
        section = "grid" if grid else "zip" if zipped else "sample"
        raise SpecProblem(
            section,
            f"the study has {' x '.join(map(str, sizes))} = {total} runs, more than the limit "
            f"of {max_runs} (raise it with --max-runs)",
        )
    points = product_points(
        grid_points(grid) if grid else None,
        zip_points(zipped) if zipped else None,
        sample_points(design) if design else None,
    )
    timeseries, timeseries_dt_s = _outputs(data)
    objective = parse_objective(mapping(data.get("report"), "report").get("objective"))
    units = mapping(data.get("report"), "report").get("units", "si")
    if units not in REPORT_UNITS:
        raise SpecProblem(
            "report.units", f"expected one of {', '.join(REPORT_UNITS)}, got {units!r}"
        )
    context = Expansion(
        data=data,
        base=base,
        points=points,
        designed=bool(grid or zipped or design),
        key_of=places.key_of,
        claim=places.claim,
        max_runs=max_runs,
        max_run_memory_gib=max_run_memory_gib,
        timeseries_dt_s=timeseries_dt_s if timeseries else None,
    )
    expanded = KINDS[kind].expand(context)  # the kind's own section
    maps = _maps(data, expanded.axes)
    runs = expanded.runs()
    if nondim_used:
        runs = nondim_columns(runs)
    return StudySpec(
        name=name,
        description=description.strip(),
        path=file.path,
        source_text=file.text,
        base=base,
        axes=expanded.axes,
        runs=runs,
        timeseries=timeseries,
        timeseries_dt_s=timeseries_dt_s,
        maps=maps,
        objective=objective,
        report_units=str(units),
        kind=kind,
        **expanded.fields(runs),  # type: ignore[arg-type]
    )


def _check_analysis(data: Mapping[object, object]) -> None:
    analysis = data.get("analysis", "simulation")
    if analysis not in ANALYSES:
        raise SpecProblem("analysis", f"must be one of {', '.join(ANALYSES)}, got {analysis!r}")


def _name(data: Mapping[object, object]) -> str:
    if "name" not in data:
        raise SpecProblem("name", "missing; every study needs a name (a slug [a-z0-9_-]+)")
    name = data["name"]
    if not isinstance(name, str) or not _SLUG.fullmatch(name):
        raise SpecProblem(
            "name", f"must be a slug of a-z, 0-9, _ and - not starting with -, got {name!r}"
        )
    if len(name) > MAX_NAME_CHARS:
        raise SpecProblem(
            "name", f"is too long: {len(name)} characters, more than {MAX_NAME_CHARS}"
        )
    return name


def _axes(
    data: Mapping[object, object], section: str, places: _Places, limit: int
) -> dict[str, tuple[Value, ...]]:
    axes: dict[str, tuple[Value, ...]] = {}
    for pname, raw in mapping(data.get(section), section).items():
        key = f"{section}.{pname}"
        spec = _parameter(pname, raw, key)
        places.claim(spec.name, key)
        axes[spec.name] = parse_axis(spec.name, raw, key, limit)
    return axes


def _outputs(data: Mapping[object, object]) -> tuple[bool, float]:
    section = mapping(data.get("outputs"), "outputs")
    check_keys(section, OUTPUT_KEYS, "outputs")
    timeseries = section.get("timeseries", True)
    if not isinstance(timeseries, bool):
        raise SpecProblem("outputs.timeseries", f"expected true or false, got {timeseries!r}")
    dt_s = float(number(section.get("timeseries_dt_s", 0.1), "outputs.timeseries_dt_s"))
    if dt_s <= 0:
        raise SpecProblem("outputs.timeseries_dt_s", f"expected a number > 0, got {dt_s!r}")
    return timeseries, dt_s


def _maps(
    data: Mapping[object, object], axes: Mapping[str, tuple[Value, ...]]
) -> tuple[MapSpec, ...]:
    section = mapping(data.get("report"), "report")
    check_keys(section, REPORT_KEYS, "report")
    raw_maps = section.get("maps") or []
    if not isinstance(raw_maps, list):
        raise SpecProblem("report.maps", "expected a list of {x: axis, y: axis}")
    numeric = [p for p, values in axes.items() if not isinstance(values[0], str)]
    allowed = ", ".join(numeric) if numeric else "none (this study varies no numeric parameter)"
    maps: list[MapSpec] = []
    for i, entry in enumerate(raw_maps):
        key = f"report.maps[{i}]"
        entry = mapping(entry, key, optional=False)
        check_keys(entry, MAP_KEYS, key)
        names: list[str] = []
        for axis in MAP_KEYS:
            value = entry.get(axis)
            if value not in numeric:
                raise SpecProblem(
                    f"{key}.{axis}", f"{value!r} is not a numeric varied axis; allowed: {allowed}"
                )
            names.append(str(value))
        if names[0] == names[1]:
            raise SpecProblem(key, f"x and y must be different axes, got {names[0]} twice")
        maps.append(MapSpec(x=names[0], y=names[1]))
    return tuple(maps)
