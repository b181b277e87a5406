"""Studies 1 and 2 on reduced configs (coarse grid, few generations), config validation.

The full studies run from make (`make study-stiffness`, `make study-geometry`); these runs
assert what a reduced run can still reach: GA/PSO + polish at the optima of
docs/case_study.md sec. 7.6 (p within 1e-3, J within 1e-4 relative), trust-constr from
(0.8, 0.8) stuck in a grid-local minimum.
"""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pipeline.config import ConfigError
from pipeline.fmi.evaluate import Evaluator
from pipeline.fmi.fmu import FMU
from pipeline.paths import CONFIGS, fmu_path
from pipeline.search import single_objective
from pipeline.studies import _common, geometry, stiffness

P_TOL = 1e-3  # per coordinate
J_REL = 1e-4


def write_config(path: Path, base: str, **changes: str) -> Path:
    """configs/<base>.toml with `key = value` lines replaced (first match, dotted tables ok)."""
    text = (CONFIGS / f"{base}.toml").read_text()
    for key, value in changes.items():
        table, _, name = key.rpartition(".")
        if table:
            head = text.index(f"[{table}]")
            part = text[head:]
            part = re.sub(rf"(?m)^{name} = .*$", f"{name} = {value}", part, count=1)
            text = text[:head] + part
        else:
            text = re.sub(rf"(?m)^{name} = .*$", f"{name} = {value}", text, count=1)
    path.write_text(text)
    tomllib.loads(text)  # still valid TOML
    return path


def reduced_stiffness(tmp: Path) -> Path:
    return write_config(
        tmp / "stiffness.toml",
        "stiffness",
        output=f'"{tmp / "stiffness"}"',
        progress="false",
        **{
            "map.n_kb": "41",
            "map.n_kt": "41",
            "ga.pop_size": "30",
            "ga.n_gen": "30",
            "pso.pop_size": "30",
            "pso.n_gen": "30",
        },
    )


@pytest.fixture(scope="module")
def study1(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("study1")
    summary = stiffness.run(reduced_stiffness(tmp))
    return tmp / "stiffness", summary


def test_default_configs_are_valid():
    s = stiffness.load(CONFIGS / "stiffness.toml")
    assert s["map"]["n_kb"] == 201 and s["map"]["n_kt"] == 201
    assert s["problem"]["variables"] == {"k_b": [0.0, 1.0], "k_t": [0.0, 1.0]}
    g = geometry.load(CONFIGS / "geometry.toml")
    assert list(g["problem"]["variables"].values()) == [
        [0.0, 1.0], [0.0, 1.0], [0.01, 0.03], [0.01, 0.03]
    ]  # fmt: skip


@pytest.mark.parametrize(
    ("changes", "key"),
    [
        ({"map.n_kbx": None}, "map.n_kbx"),  # unknown key
        ({"ga.seed": '"one"'}, "ga.seed"),  # wrong type
        ({"pso.pop_size": "2.5"}, "pso.pop_size"),  # wrong type (float for integer)
        ({"problem.variables.k_b": "[0.5, 0.5]"}, "problem.variables.k_b"),  # empty box
        ({"problem.variables.k_b": "[0.0]"}, "problem.variables.k_b"),  # not a pair
        ({"problem.variables.k_b": "[-1.0, 1.0]"}, "problem.variables.k_b"),  # outside its range
        ({"problem.objectives": '["J3"]'}, "problem.objectives"),  # no such output
        ({"problem.constraints": '["Omega > 0"]'}, "problem.constraints"),  # not a comparison
        ({"local.x0": "[1.5, 0.8]"}, "local.x0"),  # start outside the box
        ({"polish.method": '"BFGS"'}, "polish.method"),  # not a choice
    ],
)
def test_config_errors_name_the_key(tmp_path, changes, key):
    text = (CONFIGS / "stiffness.toml").read_text()
    ((name, value),) = changes.items()
    table, _, leaf = name.rpartition(".")
    if value is None:  # add an unknown key to the table
        text = text.replace(f"[{table}]", f"[{table}]\n{leaf} = 3", 1)
    else:
        head = text.index(f"[{table}]")
        text = text[:head] + re.sub(
            rf"(?m)^{leaf} = .*$", f"{leaf} = {value}", text[head:], count=1
        )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(key)):
        _common.problem_of(stiffness.load(path))


def test_geometry_config_error_names_the_key(tmp_path):
    path = write_config(
        tmp_path / "g.toml", "geometry", **{"problem.variables.delta_b": "[0.03, 0.01]"}
    )
    with pytest.raises(ConfigError, match=r"problem\.variables\.delta_b.*empty box"):
        geometry.load(path)


def test_unknown_variable_lists_the_models_parameters(tmp_path):
    text = (CONFIGS / "geometry.toml").read_text().replace("k_t = [0.0, 1.0]", "k_x = [0.0, 1.0]")
    (tmp_path / "g.toml").write_text(text)
    with pytest.raises(ConfigError) as err:
        _common.problem_of(geometry.load(tmp_path / "g.toml"))
    message = str(err.value)
    assert "problem.variables.k_x: ZeroDynamics has no real parameter 'k_x'" in message
    assert "k_b, k_t, delta_b, delta_t" in message  # the parameters it has, listed


def test_study1_optimum_matches_spec(study1, spec):
    _, s = study1
    ref = spec["optima"]["opt2"]
    for name in ("ga", "pso"):
        r = s[name]
        assert r["evaluations"] == 30 * 30
        assert np.allclose(r["polished_x"], ref["p"], rtol=0, atol=P_TOL), (name, r["polished_x"])
        assert r["polished_f"] == pytest.approx(ref["J1"], rel=J_REL), name
    o = s["optimum"]
    assert [o["p"]["k_b"], o["p"]["k_t"]] == pytest.approx(ref["p"], abs=P_TOL)
    assert o["J1"] == pytest.approx(ref["J1"], rel=J_REL)
    assert o["feasible"] and o["Omega"] > 0
    # polished GA and PSO agree (the paper: below 1e-5)
    assert s["distance_ga_pso_polished"] < 1e-4
    assert s["distance_ga_pso"] == pytest.approx(
        float(np.linalg.norm(np.subtract(s["ga"]["x"], s["pso"]["x"]))), rel=1e-12
    )


def test_study1_local_solver_is_trapped_in_a_grid_local_minimum(study1, spec):
    out, s = study1
    loc = s["local"]
    opt = s["optimum"]
    assert loc["x0"] == [0.8, 0.8]
    assert loc["path"][0] == [0.8, 0.8] and len(loc["path"]) > 5
    assert loc["distance_to_global"] > 0.1  # not the global optimum
    assert loc["cost_ratio_to_global"] == pytest.approx(loc["J1"] / opt["J1"], rel=1e-12)
    assert loc["cost_ratio_to_global"] > 10.0
    # the nearest node of the map is a grid-local minimum: recount from the saved map
    m = np.load(out / "map.npz")
    i = int(np.argmin(np.abs(m["k_b"] - loc["x"][0])))
    j = int(np.argmin(np.abs(m["k_t"] - loc["x"][1])))
    centre = m["J1"][i, j]
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            a, b = i + di, j + dj
            if 0 <= a < len(m["k_b"]) and 0 <= b < len(m["k_t"]) and m["feasible"][a, b]:
                assert m["J1"][a, b] >= centre, (a, b)
    assert loc["nearest_grid_node_is_grid_local_minimum"]


def test_study1_map_and_its_local_minima(study1, spec):
    out, s = study1
    m = np.load(out / "map.npz")
    assert m["J1"].shape == (41, 41) and s["map"]["shape"] == [41, 41]
    assert m["k_b"][0] == 0.0 and m["k_b"][-1] == 1.0
    # the map's values are the evaluator's: spot-check two nodes
    with Evaluator(fmu_path("ZeroDynamics"), ("k_b", "k_t")) as ev:
        for a, b in ((10, 30), (32, 32)):
            e = ev((m["k_b"][a], m["k_t"][b]))
            assert m["J1"][a, b] == e.values["J1"]
    assert m["J1"][32, 32] == pytest.approx(
        next(r["J1"] for r in spec["J1"] if r["p"][:2] == [0.8, 0.8]), rel=1e-6
    )
    # only (0, 0) is infeasible (Omega = 0)
    assert not m["feasible"][0, 0] and m["feasible"].sum() == 41 * 41 - 1
    assert s["infeasible_reasons"] == {"constraint Omega >= 1e-09 violated": s["infeasible"]}
    # count the grid-local minima independently of the study's vectorised count
    J = np.where(m["feasible"], m["J1"], np.inf)
    count = 0
    for a in range(41):
        for b in range(41):
            if not m["feasible"][a, b]:
                continue
            nb = J[max(a - 1, 0) : a + 2, max(b - 1, 0) : b + 2]
            count += bool(J[a, b] <= nb.min())
    assert s["map"]["local_minima"] == count
    assert count > 5  # J is non-convex, with several local minima (paper Sec. 3.1)
    gi, gj = np.unravel_index(np.argmin(J), J.shape)
    assert s["map"]["grid_minimum"]["J1"] == J[gi, gj]


def test_study1_summary_and_files(study1):
    out, s = study1
    total = s["map"]["evaluations"] + s["ga"]["evaluations"] + s["pso"]["evaluations"]
    assert s["evaluations"] > total  # + polish, local solver, checks
    assert s["infeasible"] >= 1
    assert s["seeds"] == {"ga": 1, "pso": 2}
    prov = s["provenance"]
    assert prov["fmu_sha256"]["ZeroDynamics"] == FMU(fmu_path("ZeroDynamics")).sha256
    assert prov["packages"]["pymoo"] and prov["packages"]["fmpy"]
    assert prov["config"]["map"]["n_kb"] == 41
    assert s["wall_time_s"] > 0
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["optimum"] == s["optimum"]
    for name in ("fig3_cost_map", "fig4_orbit"):
        assert (out / f"{name}.png").stat().st_size > 10_000
        assert (out / f"{name}.pdf").is_file()
    orbit = np.load(out / "orbit.npz")
    assert orbit["eps1"] == pytest.approx(orbit["x"] - orbit["r_x"], abs=0)


def test_study1_orbit_matches_spec_trajectory(study1, spec):
    """The optimum's orbit at the sample times of docs/case_study.md sec. 7.7 (1e-3 in p moves
    them a little)."""
    out, _ = study1
    orbit = np.load(out / "orbit.npz")
    ref = spec["trajectory_opt2"]
    x = np.interp(ref["s"], orbit["time"], orbit["x"])
    assert x == pytest.approx(ref["xbar"], abs=1e-5)
    case = spec["case"]  # r_x(t) = x_c + A cos(2 pi t / T_r) on the FMU's own time grid
    r_x = case["xc"] + case["A"] * np.cos(2 * np.pi * orbit["time"] / case["Tr"])
    assert orbit["r_x"] == pytest.approx(r_x, abs=1e-12)
    assert orbit["time"][-1] == pytest.approx(case["Tr"], rel=1e-12)


def test_same_seed_same_optimum():
    problem = _common.problem_of(stiffness.load(CONFIGS / "stiffness.toml"))
    with problem.evaluator() as ev:
        obj = single_objective.Objective(problem, "J1")
        settings = {"pop_size": 12, "n_gen": 6, "seed": 5}
        a = single_objective.run_search("GA", ev, obj, settings, False, "GA")
        b = single_objective.run_search("GA", ev, obj, settings, False, "GA")
        ev.workers = 2  # the same in parallel
        c = single_objective.run_search("GA", ev, obj, settings, False, "GA")
    assert a.x == b.x == c.x and a.f == b.f == c.f
    assert a.best_per_generation == c.best_per_generation


def test_study2_optima_match_spec(tmp_path, spec):
    path = write_config(
        tmp_path / "geometry.toml",
        "geometry",
        output=f'"{tmp_path / "geometry"}"',
        progress="false",
        **{"ga.pop_size": "40", "ga.n_gen": "30", "pso.pop_size": "40", "pso.n_gen": "30"},
    )
    s = geometry.run(path)
    for cost, key in (("J1", "opt4_J1"), ("J2", "opt4_J2")):
        ref = spec["optima"][key]
        o = s[cost]["optimum"]
        p = [o["p"][n] for n in ("k_b", "k_t", "delta_b", "delta_t")]
        assert p == pytest.approx(ref["p"], abs=P_TOL), cost
        assert o[cost] == pytest.approx(ref[cost], rel=J_REL), cost
        assert o["m3"] == pytest.approx(ref["m3"], abs=0.049 * P_TOL / 0.02)
        assert o["m4"] == pytest.approx(ref["m4"], abs=0.115 * P_TOL / 0.02)
        assert s[cost]["distance_ga_pso_polished"] < 1e-3
        change = o["mass_change"]
        assert change["m3_nominal"] == pytest.approx(0.049, rel=1e-12)
        assert change["m3_change_percent"] == pytest.approx(100 * (o["m3"] / 0.049 - 1), rel=1e-9)
    # J1 design: both depth bounds active (heavier links 3 and 4 help, as in the paper)
    assert s["J1"]["optimum"]["p"]["delta_b"] == pytest.approx(0.03, abs=1e-6)
    assert s["J1"]["optimum"]["p"]["delta_t"] == pytest.approx(0.03, abs=1e-6)
    # the J2 design is lighter in link 3 than the nominal depth
    assert s["J2"]["optimum"]["mass_change"]["m3_change_percent"] < 0
    assert s["infeasible"] > 0 and sum(s["infeasible_reasons"].values()) == s["infeasible"]
    assert (tmp_path / "geometry" / "fig5_geometry_orbits.png").stat().st_size > 10_000
