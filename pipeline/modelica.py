"""The Modelica package modelica/SynergisticDesign simulated with rumoca, as an independent
reference for the C FMUs (`make crosscheck`). The tests have their own, fuller helpers in
tests/modelica_tools.py; this is the part a study needs.

rumoca 0.10.2: `Session(roots=[dir]).load(file, model=...)` compiles (raises
`rumoca.CompileError` with the message), `Model.simulate(t=(0, t_end), dt=..., config=
SimConfig(solver=, rtol=, atol=), params={...})` samples at exactly 0, dt, ..., t_end. Models
with a top-level input cannot be simulated: the package wraps them (`MechanismUnforced` binds
u = 0 inside the component `mechanism`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .paths import ROOT

MODELICA_DIR = ROOT / "modelica"
PACKAGE = "SynergisticDesign"


def simulate(
    model: str,
    t_end: float,
    dt: float,
    params: Mapping[str, float] | None = None,
    component: str = "",
    rtol: float = 1e-12,
    atol: float = 1e-14,
) -> dict[str, np.ndarray]:
    """Simulate `SynergisticDesign.<model>`; with `component` the parameters are that
    component's and the results are returned under its variable names (the FMU names)."""
    import rumoca

    session = rumoca.Session(roots=[str(MODELICA_DIR)])
    compiled = session.load(str(MODELICA_DIR / PACKAGE / "package.mo"), model=f"{PACKAGE}.{model}")
    prefix = f"{component}." if component else ""
    overrides = {prefix + k: float(v) for k, v in (params or {}).items()}
    config = rumoca.SimConfig(solver="bdf", rtol=rtol, atol=atol)
    result = compiled.simulate(t=(0.0, t_end), dt=dt, config=config, params=overrides)
    time = np.asarray(result.time, dtype=float)
    if time.size == 0 or abs(time[-1] - t_end) > 1e-9 * max(1.0, t_end):
        raise RuntimeError(f"rumoca: {model} stopped before t = {t_end}: {result.termination}")
    out = {"time": time}
    for name in result.names:
        if name.startswith(prefix) and not name.startswith("$"):
            out[name[len(prefix) :]] = np.asarray(result[name], dtype=float)
    return out
