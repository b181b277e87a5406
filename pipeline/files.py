"""Results on disk: atomic writes (nothing half-written survives a kill) and provenance.

Every file is written to a temporary file in the target folder and renamed over the target.
The temporary file is created private (0600, `tempfile.mkstemp`); before the rename it gets
the mode an ordinary `open()` would have given it, 0666 minus the user's umask (0644 with
umask 022, 0664 with 002 for a group-shared results folder, 0600 with 077).
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import platform
import subprocess
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

PACKAGES = ("fmpy", "numpy", "scipy", "pymoo", "matplotlib", "tqdm", "dask", "distributed")


def umask() -> int:
    """This process's umask, read without changing it (Linux: /proc/self/status)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o077)  # elsewhere: set and restore at once (the only portable way)
    os.umask(mask)
    return mask


def _atomic(path: Path, write: Any, mode: str = "w") -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as f:
            write(f)
            f.flush()
            os.fchmod(f.fileno(), 0o666 & ~umask())  # mkstemp's 0600 -> what open() gives
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def write_json_atomic(path: str | Path, obj: Any) -> None:
    _atomic(Path(path), lambda f: json.dump(obj, f, indent=2, default=_jsonable, allow_nan=True))


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    _atomic(Path(path), lambda f: f.write(data), "wb")


def write_npz_atomic(path: str | Path, arrays: Mapping[str, np.ndarray]) -> None:
    """A compressed .npz of numeric arrays (read back with allow_pickle=False)."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, allow_pickle=False, **arrays)
    write_bytes_atomic(path, buffer.getvalue())


def write_csv_atomic(
    path: str | Path,
    columns: Mapping[str, Sequence[float] | np.ndarray],
    header: Iterable[str] = (),
) -> None:
    """A CSV with `# ` comment lines first (read with pandas `comment="#"`), then a header row."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])

    def write(f: Any) -> None:
        for line in header:
            f.write(f"# {line}\n")
        f.write(",".join(names) + "\n")
        for row in data:
            f.write(",".join(f"{v:.17g}" for v in row) + "\n")

    _atomic(Path(path), write)


def config_hash(config: Mapping[str, Any]) -> str:
    text = json.dumps(config, sort_keys=True, default=_jsonable)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).parent,
        )
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def provenance(config: Mapping[str, Any], fmus: Mapping[str, Any]) -> dict[str, Any]:
    """Where a result came from: date, code, packages, the FMUs' SHA-256, the config."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return {
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "git_commit": git_commit(),
        "python": platform.python_version(),
        "machine": f"{platform.machine()} {os.cpu_count()} cores",
        "packages": versions,
        "fmu_sha256": {name: fmu.sha256 for name, fmu in fmus.items()},
        "config_hash": config_hash(config),
        "config": dict(config),
    }
