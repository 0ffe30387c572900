"""A study-definition problem located at a key path, before the file name is attached."""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence

from pipeline.errors import StudySpecError


class SpecProblem(StudySpecError):
    """Raised by the parsing helpers; :func:`~pipeline.study.spec.load_study` adds the file.

    ``key`` is the dotted key path in the YAML (``grid.excitation.frequency_rad_s``),
    ``detail`` says what is wrong and what is allowed.
    """

    def __init__(self, key: str, detail: str) -> None:
        super().__init__(f"{key}: {detail}")
        self.key = key
        self.detail = detail


def check_keys(
    raw: Mapping[object, object], allowed: Sequence[str], key: str, *, what: str = "key"
) -> None:
    """Reject keys of ``raw`` not in ``allowed``, naming the close matches and the valid keys."""
    for name in raw:
        if name not in allowed:
            close = difflib.get_close_matches(str(name), allowed, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            where = f"{key}.{name}" if key else str(name)
            raise SpecProblem(
                where, f"unknown {what} {str(name)!r}{hint}; valid keys: {', '.join(allowed)}"
            )


def mapping(raw: object, key: str, *, optional: bool = True) -> Mapping[object, object]:
    """``raw`` as a mapping; ``None`` (an empty YAML section) is an empty one if ``optional``."""
    if raw is None and optional:
        return {}
    if not isinstance(raw, Mapping):
        raise SpecProblem(key, f"expected a mapping of keys to values, got {_kind(raw)}")
    return raw


def _kind(raw: object) -> str:
    if isinstance(raw, list):
        return "a list"
    if isinstance(raw, str):
        return f"the text {raw!r}"
    return repr(raw)
