"""A scene dict as TOML text (what every results file stores): scalars, lists of scalars and tables
of them, the only shapes a scene has. The standard library reads TOML but does not write it."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from .._errors import SceneError


def _value(value: Any, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a TOML basic string is a JSON string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v, where) for v in value) + "]"
    raise SceneError(
        f"{where}: a scene value must be a number, string, boolean or list; got {type(value).__name__}"
    )


def to_toml(data: Mapping[str, Any]) -> str:
    """TOML text of a scene dict: top-level keys first, then one ``[table]`` per nested dict."""
    lines = [f"{key} = {_value(value, key)}" for key, value in data.items() if not isinstance(value, Mapping)]
    for name, table in data.items():
        if isinstance(table, Mapping):
            lines += ["", f"[{name}]"]
            for key, value in table.items():
                if isinstance(value, Mapping):
                    raise SceneError(f"[{name}].{key}: scenes have no nested tables")
                lines.append(f"{key} = {_value(value, f'{name}.{key}')}")
    return "\n".join(lines) + "\n"
