"""The evaluator: FMU numbers against the independent SciPy model and docs/case_study.md
sec. 7, feasibility, serial == parallel, counts."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
import reference_model as rm

from pipeline.fmi.backends import PoolBackend, SerialBackend
from pipeline.fmi.evaluate import Evaluation, Evaluator, as_arrays
from pipeline.fmi.failures import words
from pipeline.fmi.rule import Constraint, Rule
from pipeline.paths import fmu_path

NAMES4 = ("k_b", "k_t", "delta_b", "delta_t")
REL = 1e-6  # docs/case_study.md sec. 7: J1, J2, accuracy, energy
#: the paper's rule: a centre of the zero dynamics, finite costs
RULE = Rule(("J1", "J2"), (Constraint.parse("Omega >= 1e-9"),))


@pytest.fixture(scope="module")
def ev4():
    with Evaluator(fmu_path("ZeroDynamics"), NAMES4, rule=RULE) as ev:
        yield ev


def spec_points(spec):
    return [row["p"] for row in spec["J1"]] + [row["p"] for row in spec["J2"]]


def test_costs_match_reference_model_and_spec(ev4, spec):
    """J1, J2, accuracy, energy at every point of docs/case_study.md sec. 7.5: FMU vs SciPy
    DOP853 model, 1e-6 rel."""
    for row in spec["J1"] + spec["J2"]:
        p = row["p"]
        e = ev4(p)
        ref = rm.simulate_zero_dynamics(rm.Design(*p))
        assert e.feasible, (p, e.reason)
        for name in ("J1", "J2", "accuracy", "energy"):
            assert e.values[name] == pytest.approx(ref[name], rel=REL), (p, name)
        assert e.values["J1"] == pytest.approx(row["J1"], rel=REL), p
        if "J2" in row:
            assert e.values["J2"] == pytest.approx(row["J2"], rel=REL), p
        assert e.values["mass"] == pytest.approx(rm.mass(rm.Design(*p)), rel=1e-12)
        assert e.values["m3"] == pytest.approx(rm.m3(rm.Design(*p)), rel=1e-12)
        assert e.values["m4"] == pytest.approx(rm.m4(rm.Design(*p)), rel=1e-12)
        assert e.values["Omega"] == pytest.approx(rm.omega(rm.Design(*p)), rel=1e-9)


def test_omega_matches_spec(ev4, spec):
    assert ev4((0.1283, 0.0, 0.02, 0.02)).values["Omega"] == pytest.approx(
        spec["Omega"]["p_ref"], rel=1e-9
    )
    assert ev4((0.8, 0.8, 0.02, 0.02)).values["Omega"] == pytest.approx(
        spec["Omega"]["p_0p8_0p8"], rel=1e-9
    )
    assert ev4((1.0, 0.0, 0.02, 0.02)).values["Omega"] == pytest.approx(
        spec["Omega"]["unit_kb"], rel=1e-9
    )


def test_two_parameter_evaluator_fixes_the_depths(spec):
    """A 2-p evaluator (delta fixed at 0.02) gives the 4-p numbers; a dict design works too."""
    with Evaluator(
        fmu_path("ZeroDynamics"), ("k_b", "k_t"), {"delta_b": 0.02, "delta_t": 0.02}
    ) as ev:
        row = spec["optima"]["opt2"]
        e = ev({"k_b": row["p"][0], "k_t": row["p"][1]})
        assert e.design == tuple(row["p"])
        assert e.values["J1"] == pytest.approx(row["J1"], rel=REL)
        with pytest.raises(ValueError, match="design keys"):
            ev({"k_b": 0.1})
        with pytest.raises(ValueError, match="2 values"):
            ev((0.1, 0.0, 0.02))


def test_unknown_parameter_names_fail_early():
    with pytest.raises(KeyError, match="no variable 'k_x'"):
        Evaluator(fmu_path("ZeroDynamics"), ("k_b", "k_x"))
    with pytest.raises(ValueError, match="both design variables and fixed"):
        Evaluator(fmu_path("ZeroDynamics"), ("k_b", "k_t"), {"k_t": 0.0})


def test_infeasible_designs_come_back_with_their_reason(ev4):
    before = (ev4.counts.evaluations, ev4.counts.infeasible)
    light = ev4((0.2, 0.0, 0.01, 0.01))  # light link 4: the orbit reaches the dyad singularity
    assert not light.feasible
    assert "dyad A-C-D near its dead point" in light.reason and "|sin q2| = " in light.reason
    assert light.kind == words("deadPoint")
    assert math.isnan(light.values["J1"]) and math.isnan(light.values["J2"])
    assert not light.ran and math.isnan(light.values["Omega"])
    assert light.initial["Omega"] < 0.0  # known from initialisation though the orbit failed
    # what the independent model says about the same design
    with pytest.raises(rm.InfeasibleDesign):
        rm.simulate_zero_dynamics(rm.Design(0.2, 0.0, 0.01, 0.01))

    rest = ev4((0.0, 0.0, 0.02, 0.02))  # no springs: Omega = 0, the mechanism does not move
    assert not rest.feasible
    assert rest.ran and rest.values["Omega"] == 0.0
    assert rest.reason == "constraint Omega >= 1e-09 violated: Omega = 0"
    assert rest.value("J1", penalty=1e4) == 1e4
    # the FMU ran: the number is kept, the design is still out
    assert math.isfinite(rest.values["J1"])

    ok = ev4((0.1283, 0.0, 0.02, 0.02))
    assert ok.feasible and ok.reason == ""
    assert ev4.counts.evaluations - before[0] == 3
    assert ev4.counts.infeasible - before[1] == 2
    assert ev4.counts.reasons.get(words("deadPoint"), 0) >= 1  # by the FMU's category
    assert ev4.counts.reasons.get("constraint Omega >= 1e-09 violated", 0) >= 1


def test_a_minimum_margin_is_the_studys_constraint():
    """issue 20 item 2: the FMU accepts designs by their error estimate whatever their margin;
    a study that wants margin says "alpha_margin >= 0.2" in [problem] constraints. Two designs
    on one line of delta_b (tests/support/data/zd_border_reference.json's line 3): the one
    at margin ~0.15 is feasible without the constraint and out with it, the one at ~0.3 in."""
    import json

    data = json.loads(
        (Path(__file__).parents[1] / "support" / "data" / "zd_border_reference.json").read_text()
    )
    line = {r["target"]: r["p"] for r in data["designs"] if r["line"] == 3}
    margin = Rule(RULE.objectives, (*RULE.constraints, Constraint.parse("alpha_margin >= 0.2")))
    with (
        Evaluator(
            fmu_path("ZeroDynamics"), NAMES4, rule=RULE, outputs=["J1", "alpha_margin"]
        ) as plain,
        Evaluator(fmu_path("ZeroDynamics"), NAMES4, rule=margin) as wants,
    ):
        low, high = plain(line[0.15]), plain(line[0.3])
        assert low.feasible and high.feasible
        assert 0.14 < low.values["alpha_margin"] < 0.16 < 0.29 < high.values["alpha_margin"]
        out = wants(line[0.15])
        assert not out.feasible and out.ran
        assert out.reason.startswith("constraint alpha_margin >= 0.2 violated: alpha_margin = 0.1")
        assert out.values["J1"] == low.values["J1"]  # the same run, only the rule differs
        assert wants(line[0.3]).feasible


def _designs(n: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    lo = np.array([0.0, 0.0, 0.01, 0.01])
    hi = np.array([1.0, 1.0, 0.03, 0.03])
    x = lo + (hi - lo) * rng.random((n, 4))
    x[0] = (0.2, 0.0, 0.01, 0.01)  # infeasible (domain)
    x[1] = (0.0, 0.0, 0.02, 0.02)  # infeasible (Omega = 0)
    return x


def _as_table(results: list[Evaluation]) -> dict[str, np.ndarray]:
    t = as_arrays(results)
    t["reason"] = np.array([r.reason for r in results])
    return t


def test_serial_and_parallel_give_the_same_numbers():
    designs = _designs(60)
    with Evaluator(fmu_path("ZeroDynamics"), NAMES4, rule=RULE) as ev:
        serial = ev.evaluate_many(designs, workers=1)
        parallel = ev.evaluate_many(designs, workers=2)
        chunked = ev.evaluate_many(designs, backend=PoolBackend(2), chunk_size=7)
        one_by_one = [ev(d) for d in designs]
        assert ev.counts.evaluations == 4 * len(designs)
    a = _as_table(serial)
    infeasible = int((~a["feasible"]).sum())
    assert infeasible >= 2
    assert ev.counts.infeasible == 4 * infeasible
    for other in (parallel, chunked, one_by_one):
        b = _as_table(other)
        for key in a:  # bit for bit, NaN where the FMU could not compute
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_backends_keep_batch_order_and_pool_workers_leave_no_extraction_behind():
    def leftovers() -> set[str]:
        return {p.name for p in Path(tempfile.gettempdir()).glob("ZeroDynamics-*")}

    batches = [[1, 2], [3], [4, 5, 6]]
    assert SerialBackend().map_batches(sum_batch, batches) == [[3], [3], [15]]
    with Evaluator(fmu_path("ZeroDynamics"), NAMES4) as ev:
        before = leftovers()
        pool = PoolBackend(2)
        try:
            assert pool.map_batches(sum_batch, batches) == [[3], [3], [15]]
            ev.evaluate_many(_designs(8), backend=pool)
        finally:
            pool.close()
        assert leftovers() == before  # the workers used the parent's extracted FMU


def sum_batch(batch: list[int]) -> list[int]:
    return [sum(batch)]
