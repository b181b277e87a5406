"""A small TOML writer for the configs tools and tests derive from the shipped ones (tables
nest as [a.b]; values are numbers, strings, booleans, lists and inline tables)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + "}"
    return repr(v)


def dumps(config: dict[str, Any], prefix: str = "") -> str:
    lines = [f"{k} = {value(v)}" for k, v in config.items() if not isinstance(v, dict)]
    for name, sub in config.items():
        if isinstance(sub, dict):
            lines += ["", f"[{prefix}{name}]", dumps(sub, f"{prefix}{name}.")]
    return "\n".join(lines)


def write(path: Path, config: dict[str, Any]) -> Path:
    path.write_text(dumps(config) + "\n")
    return path
