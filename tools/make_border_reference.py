"""Build tests/support/data/zd_border_reference.json: designs of the Pareto box near the singular
border (small alpha_margin) with the costs of the independent SciPy model at a tight
tolerance, for the test of the ZeroDynamics FMU's error estimate
(tests/fmus/test_error_estimate.py).

Two kinds of designs:
* "line": small margins lie next to the dyads' dead points: along delta_b, from 0.03 (far
  from the border) towards 0.01, |alpha| at the start of the orbit falls until a dyad
  reaches its dead point. So, for seeded random (k_b, k_t, delta_t) of the box, delta_b is
  bisected onto each TARGETS margin (the FMU's alpha_margin, with accept_error = 1 so that
  every design that does not leave the domain runs), one design per line and target;
* "front": a seeded sample of the best-known Pareto front's stored designs
  (pareto_reference_front.csv) with alpha_margin below 0.4, FRONT_PER_BAND per FRONT_BANDS
  band: the small margins a search finds.

Each design's reference: solve_ivp(DOP853, rtol 1e-13, atol 1e-16) on (x, xd, running costs),
tau_peak from its dense output (tools/make_zd_reference.tau_peak), and the reference's own
error: the largest relative difference of accuracy, energy, J1 and tau_peak to a second run at
rtol 1e-12 (a design "resolved to 1e-8" has self_error <= 1e-8).
About 30 min on 2 cores:  python tools/make_border_reference.py [--lines 7] [--workers 2]
(--front-only: keep the file's line designs, add the front's)
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "support"))

import reference_model as rm  # noqa: E402

from pipeline.files import write_json_atomic  # noqa: E402
from pipeline.fmi.fmu import FMU, FMUError  # noqa: E402
from pipeline.paths import fmu_path  # noqa: E402
from tools.make_zd_reference import tau_peak  # noqa: E402

OUT = ROOT / "tests" / "support" / "data" / "zd_border_reference.json"
SEED = 20261222
LO = np.array([0.0, 0.0, 0.01, 0.01])  # configs/pareto.toml's variables
HI = np.array([1.0, 1.0, 0.03, 0.03])
NAMES = ("k_b", "k_t", "delta_b", "delta_t")
TARGETS = (0.3, 0.15, 0.07, 0.03, 0.01, 0.003)
FRONT = ROOT / "tests" / "support" / "data" / "pareto_reference_front.csv"
FRONT_BANDS = (0.0, 0.01, 0.05, 0.2, 0.4)
FRONT_PER_BAND = 4
COSTS = ("accuracy", "energy", "J1", "tau_peak")
RTOL, RTOL_SELF = 1e-13, 1e-12


def margin(inst: object, p: np.ndarray) -> float:
    """The FMU's alpha_margin with every error estimate accepted; -1 where the orbit leaves
    the domain (a dead point, alpha changing sign)."""
    try:
        params = {**dict(zip(NAMES, map(float, p), strict=True)), "accept_error": 1.0}
        return float(inst.run(params, rm.TR, ["alpha_margin"])[0])
    except FMUError:
        return -1.0


def onto_margin(inst: object, p: np.ndarray, target: float) -> np.ndarray | None:
    """p with delta_b bisected between 0.03 and 0.01 onto alpha_margin = target (the point on
    the far side of the crossing); None if the line does not cross it."""
    hi, lo = p.copy(), p.copy()
    hi[2], lo[2] = HI[2], LO[2]
    if not margin(inst, hi) > target or not margin(inst, lo) < target:
        return None
    for _ in range(40):
        mid = 0.5 * (hi + lo)
        if margin(inst, mid) > target:
            hi = mid
        else:
            lo = mid
    return hi if margin(inst, hi) >= 0 else None


def front_designs(inst: object, rng: np.random.Generator) -> list[dict]:
    """FRONT_PER_BAND designs of the stored best-known front per FRONT_BANDS margin band."""
    lines = [ln for ln in FRONT.read_text().splitlines() if ln and not ln.startswith("#")]
    header = lines[0].split(",")
    p = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    p = p[:, [header.index(n) for n in NAMES]]
    p = p[rng.permutation(len(p))]
    out: list[dict] = []
    for lo, hi in zip(FRONT_BANDS[:-1], FRONT_BANDS[1:], strict=True):
        found = 0
        for q in p:
            if found == FRONT_PER_BAND:
                break
            m = margin(inst, q)
            if lo < m < hi:
                out.append(
                    {"line": -1, "target": hi, "p": [float(v) for v in q], "alpha_margin": m}
                )
                found += 1
    return out


def costs(p: list[float], rtol: float) -> dict[str, float]:
    design = rm.Design(*p)
    r = rm.simulate_zero_dynamics(design, rtol=rtol, atol=rtol * 1e-3)
    return {**{n: float(r[n]) for n in COSTS[:3]}, "tau_peak": tau_peak(design, r["sol"])}


def reference(p: list[float]) -> dict:
    start = time.perf_counter()
    try:
        tight, loose = costs(p, RTOL), costs(p, RTOL_SELF)
    except rm.InfeasibleDesign as err:
        return {"infeasible": str(err)}
    self_error = max(abs(loose[n] - tight[n]) / abs(tight[n]) for n in COSTS)
    return {**tight, "self_error": self_error, "seconds": time.perf_counter() - start}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--lines", type=int, default=7)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--front-only", action="store_true")
    args = parser.parse_args()
    rng = np.random.default_rng(SEED)
    inst = FMU(fmu_path("ZeroDynamics")).instantiate()
    designs: list[dict] = []
    if args.front_only:
        designs = [d for d in json.loads(OUT.read_text())["designs"] if d["kind"] == "line"]
    tries = 0
    while (
        not args.front_only
        and len({d["line"] for d in designs}) < args.lines
        and tries < 50 * args.lines
    ):
        tries += 1
        p = LO + (HI - LO) * rng.random(4)
        found = [(t, onto_margin(inst, p, t)) for t in TARGETS]
        if any(q is None for _, q in found):
            continue  # a line that does not reach every band
        line = len({d["line"] for d in designs})
        for t, q in found:
            assert q is not None
            designs.append(
                {"kind": "line", "line": line, "target": t, "p": [float(v) for v in q],
                 "alpha_margin": margin(inst, q)}
            )  # fmt: skip
    designs += [
        {"kind": "front", **d} for d in front_designs(inst, np.random.default_rng(SEED + 1))
    ]
    todo = [d for d in designs if "ref" not in d]
    print(f"{len(designs)} designs, {len(todo)} without a reference; references ...")
    start = time.perf_counter()
    with multiprocessing.get_context("fork").Pool(args.workers) as pool:
        refs = pool.map(reference, [d["p"] for d in todo], chunksize=1)
    for d, r in zip(todo, refs, strict=True):
        d["ref"] = r
    write_json_atomic(
        OUT,
        {
            "about": "ZeroDynamics designs near the singular border (kind line: alpha_margin "
            "onto TARGETS along delta_b; kind front: best-known front designs with "
            "alpha_margin < 0.4) and the independent SciPy model's costs "
            "(tools/make_border_reference.py)",
            "seed": SEED,
            "targets": list(TARGETS),
            "reference": f"solve_ivp DOP853 rtol {RTOL:g}, atol {RTOL * 1e-3:g}; self_error: "
            f"largest relative difference of {', '.join(COSTS)} to rtol {RTOL_SELF:g}",
            "built_s": round(time.perf_counter() - start, 1),
            "designs": designs,
        },
    )
    print(f"wrote {OUT} in {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
