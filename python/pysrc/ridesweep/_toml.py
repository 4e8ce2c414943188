"""A sweep's tables as TOML text, for :meth:`ridesweep.Sweep.from_dict`: strings, numbers, booleans,
lists of them, inline tables inside lists, nested tables and arrays of tables (``[[excitation_sweep]]``).
The text is parsed by the same reader as a sweep file, so a value TOML cannot hold is refused there."""

from __future__ import annotations

import json
import math
from typing import Any, Mapping


def _key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "_-" for c in k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if hasattr(v, "tolist"):  # a numpy scalar or array
        return _value(v.tolist())
    raise TypeError(f"a sweep value of type {type(v).__name__} ({v!r}): valid: str, int, float, bool, lists and dicts of them")


def _is_table_array(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and bool(v) and all(isinstance(x, Mapping) for x in v)


def _table(lines: list[str], path: list[str], table: Mapping[str, Any]) -> None:
    scalars = [(k, v) for k, v in table.items() if not isinstance(v, Mapping) and not _is_table_array(v)]
    for k, v in scalars:
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in table.items():
        if isinstance(v, Mapping):
            lines.append("")
            lines.append("[" + ".".join(_key(p) for p in path + [k]) + "]")
            _table(lines, path + [k], v)
        elif _is_table_array(v):
            for item in v:
                lines.append("")
                lines.append("[[" + ".".join(_key(p) for p in path + [k]) + "]]")
                _table(lines, path + [k], item)


def dumps(tables: Mapping[str, Any]) -> str:
    lines: list[str] = []
    _table(lines, [], tables)
    return "\n".join(lines).lstrip("\n") + "\n"
