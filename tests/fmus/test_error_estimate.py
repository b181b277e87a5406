"""The ZeroDynamics FMU's acceptance by its own error estimate (issue 20, items 1-2), near the
singular border, against the independent SciPy model.

tests/support/data/zd_border_reference.json (tools/make_border_reference.py) holds designs of
the Pareto box with delta_b bisected onto alpha_margin = 0.3, 0.15, 0.07, 0.03, 0.01, 0.003
on seeded random lines (k_b, k_t, delta_t), and best-known front designs with alpha_margin
below 0.4; for each the SciPy model's costs by DOP853 at rtol 1e-13 with the reference's own
error (self_error: the difference to rtol 1e-12, about ten times the error of the 1e-13 run).
Along the lines, below alpha_margin ~0.1 the reference itself does not resolve the costs
(self_error 1e-5 to 0.2) and below ~0.01 it finds the orbit leaving the domain.

Asserted at the FMU's defaults (tolerance 2e-10, accept_error 1e-6):
* every design the FMU accepts has a reference that resolves it (self_error <= 1e-6), is
  within 1e-6 of it in accuracy, energy, J1 and tau_peak, and within its own estimate (plus
  the reference's error and a floor of 1e-8 for the estimate's own error);
* of the designs the reference resolves to 1e-8, at most 10 % are rejected;
* a rejection is illConditioned (or a dead point), with the estimate above accept_error in
  its message;
* accept_error and alpha_margin_min decide as they say.
The box-wide accuracy is tests/fmus/test_zd_box_accuracy.py's.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from pipeline.fmi.fmu import FMUError

DATA = json.loads(
    (Path(__file__).parents[1] / "support" / "data" / "zd_border_reference.json").read_text()
)
NAMES = ("k_b", "k_t", "delta_b", "delta_t")
COSTS = ("accuracy", "energy", "J1", "tau_peak")
OUTPUTS = [*COSTS, "alpha_margin", "estimated_error"]
REL = 1e-6  # the case study's precision for integrated quantities
RESOLVED = 1e-8  # a reference this accurate decides what the FMU should accept
ESTIMATE_FLOOR = 1e-8
T_R = 0.4579


@pytest.fixture(scope="module")
def runs(zd):
    out = []
    for row in DATA["designs"]:
        try:
            values = zd.run(dict(zip(NAMES, row["p"], strict=True)), T_R, OUTPUTS)
            out.append((row, dict(zip(OUTPUTS, values, strict=True)), None))
        except FMUError as err:
            out.append((row, None, err))
    return out


def resolved(row, to: float = RESOLVED) -> bool:
    ref = row["ref"]
    return "infeasible" not in ref and ref["self_error"] <= to


def true_error(values, ref) -> float:
    return max(abs(values[n] - ref[n]) / abs(ref[n]) for n in COSTS)


def test_the_table_reaches_down_to_the_border():
    margins = [r["alpha_margin"] for r in DATA["designs"] if r["kind"] == "line"]
    assert len(margins) >= 30 and min(margins) < 0.005
    for t in DATA["targets"]:  # every band has designs
        assert sum(abs(m / t - 1) < 0.05 for m in margins) >= 5, t
    p = np.array([r["p"] for r in DATA["designs"]])
    assert np.all(p >= [0, 0, 0.01, 0.01]) and np.all(p <= [1, 1, 0.03, 0.03])


def test_accepted_designs_are_right_to_1e6_and_within_their_estimate(runs):
    checked, worst, worst_ratio = 0, 0.0, 0.0
    for row, values, _ in runs:
        if values is None:
            continue
        assert resolved(row, REL), ("accepted, but the reference does not resolve it", row)
        err = true_error(values, row["ref"])
        assert err <= REL, (row["p"], values, row["ref"])
        bound = values["estimated_error"] + row["ref"]["self_error"] + ESTIMATE_FLOOR
        assert err <= bound, (row["p"], err, values["estimated_error"])
        assert values["estimated_error"] <= REL
        worst = max(worst, err)
        worst_ratio = max(worst_ratio, err / max(values["estimated_error"], ESTIMATE_FLOOR))
        checked += 1
    assert checked >= 8
    print(f"{checked} accepted, worst error {worst:.1e}, worst error/estimate {worst_ratio:.2f}")


def test_few_resolvable_designs_are_rejected(runs):
    resolvable = [(row, values) for row, values, _ in runs if resolved(row)]
    rejected = [row["p"] for row, values in resolvable if values is None]
    print(f"rejected {len(rejected)} of {len(resolvable)} designs resolved to {RESOLVED:g}")
    assert len(resolvable) >= 4
    assert len(rejected) <= 0.1 * len(resolvable), rejected


def test_rejections_say_why_with_the_estimate(runs):
    for row, values, err in runs:
        if values is not None:
            continue
        assert err.category in ("illConditioned", "deadPoint"), (row["p"], str(err))
        m = re.search(r"estimated relative error ([0-9.e+-]+)", str(err))
        if err.category == "illConditioned" and m:
            assert float(m.group(1)) > REL, str(err)


def test_accept_error_decides(zd, runs):
    """A border design accepted with estimate e: the same outputs at accept_error = 2 e; at
    e / 2 either rejected (illConditioned, e / 2 in the message) or accepted with the third
    solution's costs, whose estimate is <= e / 2 and which lie within 2 e of the first ones;
    accept_error out of range is refused by name."""
    row, values = next(
        (r, v) for r, v, _ in runs if v is not None and 1e-9 < v["estimated_error"] < 5e-7
        and v["alpha_margin"] < 0.4
    )  # fmt: skip
    e = values["estimated_error"]
    params = dict(zip(NAMES, row["p"], strict=True))
    again = zd.run({**params, "accept_error": 2 * e}, T_R, OUTPUTS)
    np.testing.assert_array_equal(again, [values[n] for n in OUTPUTS])
    try:
        got = zd.run({**params, "accept_error": e / 2}, T_R, OUTPUTS)
        tight = dict(zip(OUTPUTS, got, strict=True))
    except FMUError as err:
        assert err.category == "illConditioned"
        assert f"> accept_error = {e / 2:g}" in str(err)
    else:
        assert tight["estimated_error"] <= e / 2
        for n in COSTS:
            assert tight[n] == pytest.approx(values[n], rel=2 * e), n
    with pytest.raises(FMUError, match=r"accept_error = 0 is outside the allowed range"):
        zd.start({**params, "accept_error": 0.0})


def test_far_from_the_border_the_estimate_is_the_box_bound(zd):
    """alpha_margin >= 0.4: the estimate is the bound measured over the box (2.5e3 x the
    tolerance, plus the table's share), with no second solution."""
    for tol in (2e-10, 1e-11):
        margin, est = zd.run({}, T_R, ["alpha_margin", "estimated_error"], tol)
        assert margin > 0.4
        assert est == pytest.approx(2.5e3 * tol, rel=1e-3)


def test_alpha_margin_min_still_cuts_when_set(zd, runs):
    row, values = next(
        (r, v) for r, v, _ in runs if v is not None and 0.1 < v["alpha_margin"] < 0.2
    )
    params = dict(zip(NAMES, row["p"], strict=True))
    with pytest.raises(FMUError, match=r"alpha_margin = 0.1\d+ < alpha_margin_min = 0.2"):
        zd.run({**params, "alpha_margin_min": 0.2}, T_R, ["J1"])
    assert zd.run({**params, "alpha_margin_min": 0.1}, T_R, ["J1"])[0] == values["J1"]
