"""The ZeroDynamics FMU over the whole 4-parameter box against the independent SciPy model.

tests/support/data/zd_box_reference.json (tools/make_zd_reference.py) holds 1000 seeded random
designs of [0, 1]^2 x [0.01, 0.03]^2, the four corners of the delta box (each with two
stiffnesses), and 24 designs bisected along delta_b to the border of what the FMU accepts
(its estimated error at accept_error, or a dyad at its dead point), with the SciPy model's
costs at rtol 1e-12 for every accepted design.

Asserted at the FMU's default tolerance: accuracy, energy, J1, J2 within 1e-6 relative
(energy: or 1e-12 absolute) and tau_peak within 1e-6 on every accepted design; every design
the FMU accepts has a reference (the FMU and the table agree on the verdicts); the
ill-conditioned designs it rejects are few; one doStep and 100 doSteps give the same costs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import reference_model as rm

from pipeline.fmi.fmu import FMUError

DATA = json.loads(
    (Path(__file__).parents[1] / "support" / "data" / "zd_box_reference.json").read_text()
)
NAMES = ("k_b", "k_t", "delta_b", "delta_t")
COSTS = ("accuracy", "energy", "J1", "J2")
REL, ENERGY_ABS, TAU_REL = 1e-6, 1e-12, 1e-6
T_R = 0.4579


@pytest.fixture(scope="module")
def runs(zd):
    """Every design of the table through the FMU at its default tolerance."""
    names = [*COSTS, "tau_peak", "alpha_margin", "dyad_margin"]
    out = []
    for row in DATA["designs"]:
        params = dict(zip(NAMES, row["p"], strict=True))
        try:
            values = zd.run(params, T_R, names)
            out.append((row, dict(zip(names, values, strict=True)), ""))
        except FMUError as err:
            out.append((row, None, err.category))
    return out


def test_the_table_covers_the_box_its_corners_and_the_border():
    kinds = [r["kind"] for r in DATA["designs"]]
    assert kinds.count("random") == 1000 and kinds.count("corner") == 8
    assert kinds.count("border") >= 20
    p = np.array([r["p"] for r in DATA["designs"] if r["kind"] == "random"])
    assert np.all(p >= [0, 0, 0.01, 0.01]) and np.all(p <= [1, 1, 0.03, 0.03])
    corners = {(r["p"][2], r["p"][3]) for r in DATA["designs"] if r["kind"] == "corner"}
    assert corners == {(0.01, 0.01), (0.01, 0.03), (0.03, 0.01), (0.03, 0.03)}


def test_every_accepted_design_is_accurate_to_1e6(runs):
    worst = dict.fromkeys([*COSTS, "tau_peak"], 0.0)
    checked = 0
    for row, values, _ in runs:
        if values is None:
            continue
        ref = row["ref"]
        assert ref is not None, (
            f"the FMU accepts {row['p']} but the table has no reference for it: regenerate it "
            "with tools/make_zd_reference.py"
        )
        for name in COSTS:
            err = abs(values[name] - ref[name])
            rel = err / abs(ref[name])
            worst[name] = max(worst[name], rel)
            ok = rel <= REL or (name == "energy" and err <= ENERGY_ABS)
            assert ok, (row["kind"], row["p"], name, values[name], ref[name], rel)
        rel = abs(values["tau_peak"] - ref["tau_peak"]) / ref["tau_peak"]
        worst["tau_peak"] = max(worst["tau_peak"], rel)
        assert rel <= TAU_REL, (row["p"], values["tau_peak"], ref["tau_peak"])
        checked += 1
    assert checked >= 900  # the box's accepted designs (915 when the table was built)
    print("worst relative errors over the box:", {k: f"{v:.1e}" for k, v in worst.items()})


def test_verdicts_agree_with_the_table_and_rejections_are_few(runs):
    """The FMU rejects what the table says it rejects, for the same kind of reason; designs
    rejected as ill-conditioned are a small part of the rest of the box."""
    ill, dyad, other = 0, 0, []
    for row, values, why in runs:
        assert (values is not None) == row["fmu"]["accepted"], (row["p"], why)
        if values is None and row["kind"] == "random":
            if why == "illConditioned":  # the FMU's log category of the rejection
                ill += 1
            elif why == "deadPoint":
                dyad += 1
            else:
                other.append(why)
    assert not other, other
    random = sum(r["kind"] == "random" for r in DATA["designs"])
    print(f"rejected of {random}: {dyad} at a dyad's dead point, {ill} ill-conditioned")
    # of the designs the domain alone admits, the conditioning margin rejects well under 5 %
    assert ill / (random - dyad) < 0.05


def test_a_stage_outside_the_domain_is_retried_with_a_shorter_step(zd):
    """A stiff design: the first step's stages (from the step the FMU takes first) reach
    g_y = 0, which ARKODE's ERKStep would take as the end of the run; the stepper retries
    shorter steps, and the design is rejected for what its orbit really meets: the dyad A-C-D
    at its dead point near x = -0.0370, 30 ms later (as with SUNDIALS' own tiny first step)."""
    params = dict(
        zip(
            NAMES,
            [0.04819695391716006, 0.7380007645965897, 0.011898969881486974, 0.01767166266879512],
            strict=True,
        )
    )
    with pytest.raises(FMUError) as err:
        zd.run(params, T_R, ["J1"])
    assert err.value.category == "deadPoint", str(err.value)
    assert "dyad A-C-D near its dead point at x = -0.0370" in str(err.value)


def test_border_designs_sit_at_the_border(zd, runs):
    """The border designs are accepted with an estimate at most accept_error, and within 1e-6
    of delta_b towards the rejected side (1e-9, 1e-8, 1e-7, 1e-6 further) almost every one
    has a rejected neighbour (ill-conditioned or at a dead point). The edge is not sharp: the
    estimate there is the difference of two solutions near their accuracy, and moves between
    ~1e-7 and 1e-6 with delta_b changes of 1e-9."""
    border = [(row, v) for row, v, _ in runs if row["kind"] == "border" and v is not None]
    assert len(border) >= 20
    kinds, edged = set(), 0
    for row, _ in border:
        p = dict(zip(NAMES, row["p"], strict=True))
        est = zd.run(p, T_R, ["estimated_error"])[0]
        assert 0 < est <= 1e-6, (row["p"], est)
        for step in (1e-9, 1e-8, 1e-7, 1e-6):
            try:
                zd.run({**p, "delta_b": p["delta_b"] - step}, T_R, ["J1"])
            except FMUError as err:
                assert err.category in ("illConditioned", "deadPoint"), str(err)
                kinds.add(err.category)
                edged += 1
                break
    print(f"{edged} of {len(border)} border designs with a rejected neighbour:", sorted(kinds))
    assert edged >= 0.8 * len(border)


def test_the_table_is_the_reference_models_today():
    """Three table entries recomputed with the SciPy model now (the table is not stale)."""
    rng = np.random.default_rng(5)
    rows = [r for r in DATA["designs"] if r["ref"] and r["kind"] == "random"]
    for i in rng.choice(len(rows), size=3, replace=False):
        row = rows[i]
        r = rm.simulate_zero_dynamics(rm.Design(*row["p"]), rtol=1e-12, atol=1e-15)
        for name in COSTS:
            assert r[name] == pytest.approx(row["ref"][name], rel=1e-9), (row["p"], name)


@pytest.mark.parametrize("stop_defined", [True, False], ids=["stopTime", "no stopTime"])
def test_one_step_and_hundred_steps_give_the_same_costs(zd, stop_defined):
    """With stopTime the internal steps do not depend on the communication points: bitwise
    the same; without it the FMU stops at every point, and the costs agree to 1e-8 (measured
    3.6e-10) away from the conditioning margin, where the verdict itself can move with the
    steps (there: with stopTime, bitwise)."""
    rows = [r for r in DATA["designs"] if r["fmu"]["accepted"]]
    if not stop_defined:  # away from the margin, where the verdict cannot flip
        rows = [r for r in rows if r["fmu"]["alpha_margin"] > 0.41]
    rng = np.random.default_rng(11)
    picked = [rows[i] for i in rng.choice(len(rows), size=20, replace=False)]
    picked += [r for r in rows if r["kind"] == "corner"]
    if stop_defined:
        picked += [r for r in rows if r["kind"] == "border"][:8]
    worst = 0.0
    for row in picked:
        params = dict(zip(NAMES, row["p"], strict=True))
        stop = T_R if stop_defined else None
        zd.start(params, stop_time=stop)
        zd.step(T_R)
        one = zd.get(list(COSTS))
        zd.start(params, stop_time=stop)
        h = T_R / 100
        for k in range(100):
            zd.step(T_R - zd.time if k == 99 else h)  # end exactly at T_r
        many = zd.get(list(COSTS))
        rel = np.abs(one - many) / np.abs(many)
        if stop_defined:
            np.testing.assert_array_equal(one, many, err_msg=str(row["p"]))
        else:
            assert np.all(rel <= 1e-8), (row["p"], rel)
        worst = max(worst, float(rel.max()))
    print(f"1 vs 100 doSteps ({'with' if stop_defined else 'without'} stopTime): {worst:.1e}")
