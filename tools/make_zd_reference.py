"""Build tests/support/data/zd_box_reference.json: the costs of designs over the whole 4-parameter
box, computed by the independent SciPy model (tests/support/reference_model.py) at a tight
tolerance, for the test that holds the ZeroDynamics FMU to them
(tests/fmus/test_zd_box_accuracy.py).

Designs (seeded):
* 1000 uniform in [0, 1]^2 x [0.01, 0.03]^2,
* the four corners of the delta box, each with the paper's k = (0.1283, 0) and with (0.5, 0.5),
* designs at the border of what the FMU accepts: bisection in delta_b between an accepted and
  a rejected design (the estimated error -> accept_error, or a dyad -> its dead point), the
  last accepted point kept.

For every design the FMU's verdict (accepted, or the reason) is stored; the reference is
computed for the accepted ones: solve_ivp(DOP853, rtol 1e-12; 1e-13 where the FMU's
alpha_margin is below 0.4, where 1e-12 is off by up to ~1e-6) on (x, xd, running costs),
tau_peak from its 7th-order dense output (sampled, then refined by a bounded scalar search).
References already in the file are kept (a design's reference does not depend on the FMU),
so after an FMU change only the verdicts and the new border designs are computed.
From scratch ~45 min on 2 cores:  python tools/make_zd_reference.py [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "support"))

import reference_model as rm  # noqa: E402

from pipeline.files import write_json_atomic  # noqa: E402
from pipeline.fmi.fmu import FMU, FMUError  # noqa: E402
from pipeline.paths import fmu_path  # noqa: E402

OUT = ROOT / "tests" / "support" / "data" / "zd_box_reference.json"
SEED = 20261216
N_RANDOM = 1000
LO = np.array([0.0, 0.0, 0.01, 0.01])
HI = np.array([1.0, 1.0, 0.03, 0.03])
NAMES = ("k_b", "k_t", "delta_b", "delta_t")
RTOL = 1e-12
RTOL_BORDER, BORDER_MARGIN = 1e-13, 0.4
OUTPUTS = ("accuracy", "energy", "J1", "J2", "tau_peak", "alpha_margin", "dyad_margin")


def fmu_verdict(inst: object, p: np.ndarray) -> dict:
    try:
        values = inst.run(dict(zip(NAMES, map(float, p), strict=True)), rm.TR, list(OUTPUTS))
    except FMUError as err:
        return {"accepted": False, "reason": str(err).split(" failed: ", 1)[-1]}
    return {"accepted": True, **{n: float(v) for n, v in zip(OUTPUTS, values, strict=True)}}


def tau_peak(design: rm.Design, sol: object) -> float:
    def neg(t: float) -> float:
        x, xd = sol(t)[:2]
        return -abs(rm.zd_tau0(design, float(x), float(xd)))

    ts = np.linspace(0.0, rm.TR, 2001)
    values = np.array([-neg(t) for t in ts])
    k = int(np.argmax(values))
    lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, len(ts) - 1)]
    res = minimize_scalar(neg, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    return float(max(values[k], -res.fun))


def reference(job: tuple[list[float], float]) -> dict:
    p, rtol = job
    design = rm.Design(*p)
    start = time.perf_counter()
    try:
        r = rm.simulate_zero_dynamics(design, rtol=rtol, atol=rtol * 1e-3)
    except rm.InfeasibleDesign as err:
        return {"infeasible": str(err)}
    return {
        "accuracy": r["accuracy"],
        "energy": r["energy"],
        "J1": r["J1"],
        "J2": r["J2"],
        "tau_peak": tau_peak(design, r["sol"]),
        "rtol": rtol,
        "seconds": time.perf_counter() - start,
    }


def border_designs(inst: object, rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Pairs (accepted, rejected) along delta_b at random (k_b, k_t, delta_t), bisected to the
    last accepted point."""
    out: list[np.ndarray] = []
    tries = 0
    while len(out) < n and tries < 50 * n:
        tries += 1
        p = LO + (HI - LO) * rng.random(4)
        a, b = p.copy(), p.copy()
        a[2], b[2] = 0.03, 0.01
        if not fmu_verdict(inst, a)["accepted"] or fmu_verdict(inst, b)["accepted"]:
            continue
        for _ in range(30):
            m = a.copy()
            m[2] = 0.5 * (a[2] + b[2])
            if fmu_verdict(inst, m)["accepted"]:
                a = m
            else:
                b = m
        out.append(a)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--random", type=int, default=N_RANDOM)
    args = parser.parse_args()
    rng = np.random.default_rng(SEED)
    inst = FMU(fmu_path("ZeroDynamics")).instantiate()
    designs = [("random", LO + (HI - LO) * rng.random(4)) for _ in range(args.random)]
    for db in (0.01, 0.03):
        for dt in (0.01, 0.03):
            for k in ((0.1283, 0.0), (0.5, 0.5)):
                designs.append(("corner", np.array([*k, db, dt])))
    designs += [("border", p) for p in border_designs(inst, rng, 24)]
    verdicts = [fmu_verdict(inst, p) for _, p in designs]
    known: dict[tuple[float, ...], dict] = {}
    if OUT.is_file():
        for row in json.loads(OUT.read_text())["designs"]:
            if row["ref"]:
                known[tuple(row["p"])] = row["ref"]
    accepted = [i for i, v in enumerate(verdicts) if v["accepted"]]

    def rtol_of(i: int) -> float:
        return RTOL_BORDER if verdicts[i]["alpha_margin"] < BORDER_MARGIN else RTOL

    def have(i: int) -> bool:
        ref = known.get(tuple(map(float, designs[i][1])))
        return ref is not None and ref.get("rtol", RTOL) == rtol_of(i)

    todo = [i for i in accepted if not have(i)]
    print(
        f"{len(designs)} designs, {len(accepted)} accepted by the FMU, {len(todo)} without a "
        "reference yet: computing them ..."
    )
    start = time.perf_counter()
    with multiprocessing.get_context("fork").Pool(args.workers) as pool:
        jobs = [(list(map(float, designs[i][1])), rtol_of(i)) for i in todo]
        refs = pool.map(reference, jobs, chunksize=1)
    by_index = dict(zip(todo, refs, strict=True))
    for i in accepted:
        by_index.setdefault(i, known.get(tuple(map(float, designs[i][1]))))
    rows = []
    for i, ((kind, p), v) in enumerate(zip(designs, verdicts, strict=True)):
        rows.append({"kind": kind, "p": [float(x) for x in p], "fmu": v, "ref": by_index.get(i)})
    write_json_atomic(
        OUT,
        {
            "about": "ZeroDynamics costs over the 4-parameter box: the FMU's verdict and the "
            "independent SciPy model's values (tools/make_zd_reference.py)",
            "seed": SEED,
            "reference": f"solve_ivp DOP853 rtol {RTOL:g}, atol {RTOL * 1e-3:g} ({RTOL_BORDER:g}, "
            f"{RTOL_BORDER * 1e-3:g} where the FMU's alpha_margin < {BORDER_MARGIN:g})",
            "built_s": round(time.perf_counter() - start, 1),
            "designs": rows,
        },
    )
    print(f"wrote {OUT} in {time.perf_counter() - start:.0f} s")
    assert all(math.isfinite(r.get("J1", 0.0)) for r in by_index.values() if r)


if __name__ == "__main__":
    main()
