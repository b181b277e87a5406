"""Load, compile and simulate the Modelica package with rumoca, returning numpy arrays.

The independent reference for the C FMUs (`make crosscheck`, tests/test_modelica*.py);
rumoca is a dev dependency, imported when a model is loaded. rumoca facts this module
relies on (rumoca 0.10.2):

* ``rumoca.Session(roots=[...]).load(path, model="Pkg.Model")`` compiles one model and
  raises ``rumoca.CompileError`` (message in ``str(err)``) on name errors or an
  unbalanced model. A Session also reads the other ``.mo`` files of the folder of
  ``path``: keep one file per package and put scratch models in their own folder.
* ``Model.simulate(t=(0, t_end), dt=..., config=rumoca.SimConfig(solver="bdf", rtol=...,
  atol=...), params={...})`` returns a ``Result`` sampled at exactly ``0, dt, ..., t_end``;
  ``Result[name]`` is a list, ``Result.time`` a numpy array. Parameter overrides are
  applied without recompiling, and parameters bound to them are recomputed.
* Models with a top-level ``input`` cannot be simulated (``inputs=`` is not implemented):
  the package has wrappers (``MechanismUnforced``, ...) that bind ``u`` inside a
  component ``mechanism``; pass ``component="mechanism"`` to address its variables by the
  FMU names.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .paths import ROOT

if TYPE_CHECKING:
    import rumoca

MODELICA_DIR = ROOT / "modelica"
PACKAGE = "SynergisticDesign"
PACKAGE_FILE = MODELICA_DIR / PACKAGE / "package.mo"

DEFAULT_SOLVER = "bdf"
DEFAULT_RTOL = 1e-12
DEFAULT_ATOL = 1e-14


@dataclass(frozen=True)
class Trajectory:
    """Simulation output: ``time`` and one array per variable, indexed by name."""

    model: str
    time: np.ndarray
    values: Mapping[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "time":
            return self.time
        try:
            return self.values[name]
        except KeyError:
            raise KeyError(f"{self.model} has no variable {name!r}") from None

    def __contains__(self, name: object) -> bool:
        return name in self.values

    def __iter__(self) -> Iterator[str]:
        return iter(self.values)

    def final(self, name: str) -> float:
        """Value of ``name`` at the end of the run."""
        return float(self[name][-1])


def qualified(name: str) -> str:
    """``"ZeroDynamics"`` -> ``"SynergisticDesign.ZeroDynamics"`` (full names pass through)."""
    return name if name.startswith(PACKAGE + ".") else f"{PACKAGE}.{name}"


def load_model(name: str) -> rumoca.Model:
    """Compile a model of the package; raises ``rumoca.CompileError`` if it does not compile."""
    import rumoca

    return rumoca.Session(roots=[str(MODELICA_DIR)]).load(str(PACKAGE_FILE), model=qualified(name))


def load_file(path: Path, model: str) -> rumoca.Model:
    """Compile ``model`` from ``path`` with the package on the library path.

    ``path`` must be alone in its folder (see the module docstring)."""
    import rumoca

    return rumoca.Session(roots=[str(MODELICA_DIR)]).load(str(path), model=model)


def simulate(
    model: rumoca.Model | str,
    t_end: float,
    dt: float,
    params: Mapping[str, float] | None = None,
    *,
    component: str = "",
    solver: str = DEFAULT_SOLVER,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
) -> Trajectory:
    """Simulate over ``[0, t_end]`` with output every ``dt``.

    With ``component="mechanism"`` the parameters are given and the results returned
    under the names of that component (``k_b`` for ``mechanism.k_b``); other variables
    are dropped. Raises ``RuntimeError`` if the run stops before ``t_end``."""
    import rumoca

    compiled = load_model(model) if isinstance(model, str) else model
    prefix = f"{component}." if component else ""
    overrides = {prefix + key: float(value) for key, value in (params or {}).items()}
    config = rumoca.SimConfig(solver=solver, rtol=rtol, atol=atol)
    result = compiled.simulate(t=(0.0, t_end), dt=dt, config=config, params=overrides)
    time = np.asarray(result.time, dtype=float)
    if time.size == 0 or abs(time[-1] - t_end) > 1e-9 * max(1.0, abs(t_end)):
        stop = time[-1] if time.size else None
        raise RuntimeError(
            f"{compiled.name} stopped at t = {stop} before {t_end}: {result.termination}"
        )
    values = {
        name[len(prefix) :]: np.asarray(result[name], dtype=float)
        for name in result.names
        if name.startswith(prefix) and not name.startswith("$")
    }
    return Trajectory(model=compiled.name, time=time, values=values)
