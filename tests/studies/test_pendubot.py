"""The studies on the spring pendubot (configs/pendubot_*.toml, issue 22) at reduced size,
held against the independent joint-space model tests/support/pendubot_model.py.

* cost map: its best node's J1 is the model's there (1e-6 relative);
* GA and PSO, each polished, agree on the J1 optimum (1e-3 per coordinate) and it is the
  model's: J1 = accuracy + R energy where accuracy does not depend on k_1 (a spring on the
  actuated joint does not enter the zero dynamics) and energy is a quadratic in k_1 (tau_0 is
  affine in k_1), so at the optimum's k_2 the model's k_1* is the vertex of a parabola
  through three points;
* the Pareto front is nondominated, and its accuracy, energy and mass at seeded front rows
  are the model's (1e-6; mass exactly m_1 + m_2 + m_tip);
* stabilize at the J1 optimum from the start 2 mm, 1 mm off the orbit: the distance to the
  orbit falls period by period below 1e-3 (from ~3e-2).
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pendubot_model as pm
import pytest

from pipeline import toml_write
from pipeline.config import ConfigError
from pipeline.paths import CONFIGS, FMU_DIR, ROOT
from pipeline.search.problem import resolve_fmu
from pipeline.studies import pareto, stabilize, stiffness

COST_REL = 1e-6
P_TOL = 1e-3
#: the full study's J1 optimum (configs/pendubot_stabilize.toml [design_J1])
OPTIMUM = (1.1082518473477614, 0.9980359555259272)


def fmu(name: str) -> str:
    path = FMU_DIR / "pendubot" / "fmi2" / f"{name}.fmu"
    assert path.is_file(), (
        f"{path} is missing: build it with `make fmus MECHANISM=configs/mechanisms/pendubot.toml`"
    )
    return str(path)


def config_of(name: str, out: Path, **tables: dict) -> dict:
    """configs/<name>.toml with its output in `out`, the pendubot's FMUs from FMU_DIR (as
    SYNERGY_FMU_DIR says) and `tables` merged in."""
    config = tomllib.loads((CONFIGS / f"{name}.toml").read_text())
    config.update(output=str(out), progress=False)
    if "problem" in config:
        config["problem"]["fmu"] = fmu("ZeroDynamics")
    for table, values in tables.items():
        config[table] = {**config.get(table, {}), **values} if isinstance(values, dict) else values
    return config


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pendubot_stiffness")
    config = config_of(
        "pendubot_stiffness",
        tmp / "out",
        map={"n_1": 21, "n_2": 41},
        ga={"pop_size": 30, "n_gen": 30},
        pso={"pop_size": 30, "n_gen": 30},
        local={"maxiter": 30},
        orbit={"n_steps": 36},
    )
    return stiffness.run(toml_write.write(tmp / "stiffness.toml", config))


def model_j1(k_1: float, k_2: float) -> float:
    return pm.zero_dynamics(pm.Pendubot(k_1, k_2))["J1"]


def test_cost_map_minimum_is_the_models_J1(study):
    best = study["map"]["grid_minimum"]
    assert study["map"]["shape"] == [21, 41]
    k_1, k_2 = best["p"]
    assert (k_1, k_2) == pytest.approx((1.1, 1.0), abs=1e-12)  # the node next to the optimum
    assert best["J1"] == pytest.approx(model_j1(k_1, k_2), rel=COST_REL)


def test_ga_and_pso_agree_on_the_models_optimum(study):
    ga, pso_run = study["ga"]["polished_x"], study["pso"]["polished_x"]
    assert np.allclose(ga, pso_run, rtol=0, atol=P_TOL)
    o = study["optimum"]
    p = (o["p"]["k_1"], o["p"]["k_2"])
    assert p == pytest.approx(OPTIMUM, abs=P_TOL)
    assert o["J1"] == pytest.approx(model_j1(*p), rel=COST_REL)
    # the model's best k_1 at this k_2: the vertex of J1(k_1), a parabola
    ks = np.array([0.5, 1.1, 1.7])
    a, b, _ = np.polyfit(ks, [model_j1(k, p[1]) for k in ks], 2)
    assert p[0] == pytest.approx(-b / (2 * a), abs=P_TOL)


def test_the_maps_grid_sizes_take_the_five_bars_names_too(tmp_path):
    base = config_of("pendubot_stiffness", tmp_path / "out")
    del base["map"]["n_1"], base["map"]["n_2"]
    base["map"].update(n_kb=11, n_kt=13)
    loaded = stiffness.load(toml_write.write(tmp_path / "a.toml", base))
    assert (loaded["map"]["n_1"], loaded["map"]["n_2"]) == (11, 13)
    base["map"]["n_1"] = 21
    with pytest.raises(ConfigError, match=r"map\.n_kb = 11 and map\.n_1 = 21: give one of them"):
        stiffness.load(toml_write.write(tmp_path / "b.toml", base))


@pytest.fixture(scope="module")
def front(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pendubot_pareto")
    config = config_of(
        "pendubot_pareto",
        tmp / "out",
        nsga2={"pop_size": 40},
        termination={"n_gen": 15},
        refine={"rounds": 1, "inside": 6, "maxiter": 4, "max_evals_per_solve": 40,
                "max_evaluations": 0},
        densify={"passes": 0, "evaluations": 0},
        criticality={"enabled": False},
        checkpoint={"every": 0},
    )  # fmt: skip
    pareto.run(toml_write.write(tmp / "pareto.toml", config))
    return pd.read_csv(tmp / "out" / "front.csv", comment="#")


def test_front_is_nondominated_and_the_models(front):
    f = front[["accuracy", "energy", "mass"]].to_numpy()
    assert len(f) > 50
    dominated = [bool(np.any(np.all(f <= row, axis=1) & np.any(f < row, axis=1))) for row in f]
    assert not any(dominated)
    rows = np.random.default_rng(22).choice(len(front), 3, replace=False)
    for i in rows:
        k_1, k_2, m_tip = (float(front.loc[i, n]) for n in ("k_1", "k_2", "m_tip"))
        model = pm.Pendubot(k_1, k_2, m_tip)
        expected = pm.zero_dynamics(model)
        assert front.loc[i, "accuracy"] == pytest.approx(expected["accuracy"], rel=COST_REL)
        assert front.loc[i, "energy"] == pytest.approx(expected["energy"], rel=COST_REL, abs=1e-14)
        assert front.loc[i, "mass"] == pytest.approx(model.mass, rel=1e-15)


def test_stabilize_converges_from_a_start_off_the_orbit(tmp_path):
    config = tomllib.loads((CONFIGS / "pendubot_stabilize.toml").read_text())
    config.update(
        output=str(tmp_path / "out"),
        progress=False,
        plant_fmu=fmu("Mechanism"),
        controller_fmu=fmu("OrbitalStabilizer"),
        zd_fmu=fmu("ZeroDynamics"),
    )
    config["simulation"].update(periods=4, sweep_steps=[1e-3])
    config["robustness"]["samples"] = 1
    stabilize.run(toml_write.write(tmp_path / "stabilize.toml", config))
    s = json.loads((tmp_path / "out" / "summary.json").read_text())["designs"]["J1"]
    assert s["start"][:2] == pytest.approx([-0.23 + 0.002, 0.10 + 0.001], abs=1e-15)
    assert s["design"] == {"k_1": OPTIMUM[0], "k_2": OPTIMUM[1], "m_tip": 0.05}
    loop = s["closed_loop"]
    assert loop["completed"]
    d = loop["d_at_period_ends"]
    assert d[0] < 0.01 and d[-1] < 1e-3
    assert np.all(np.diff(d[:3]) < 0)
    assert s["controller"]["floquet_max_modulus"] < 1.0


def test_a_configs_fmu_path_is_relative_to_the_repository_root(tmp_path, monkeypatch):
    """`[problem] fmu = "build/fmus/pendubot/fmi2/ZeroDynamics.fmu"` names the same file from
    any working directory (as plant_fmu and controller_fmu do)."""
    monkeypatch.chdir(tmp_path)
    relative = "build/fmus/pendubot/fmi2/ZeroDynamics.fmu"
    assert resolve_fmu(relative) == ROOT / relative
    assert resolve_fmu(str(tmp_path / "a.fmu")) == tmp_path / "a.fmu"
    assert resolve_fmu("ZeroDynamics") == FMU_DIR / "fmi2" / "ZeroDynamics.fmu"


def stabilize_config(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "stabilize.toml"
    body = (CONFIGS / "pendubot_stabilize.toml").read_text()
    for name in ("Mechanism", "OrbitalStabilizer", "ZeroDynamics"):
        body = body.replace(f'"build/fmus/pendubot/fmi2/{name}.fmu"', f'"{fmu(name)}"')
    head, _, rest = body.partition("[design_J1]")
    path.write_text(head + text + "\n[controller]" + rest.partition("[controller]")[2])
    return path


@pytest.mark.parametrize(
    "designs, message",
    [
        ("", r"missing table \[design_<name>\]: expected at least one"),
        ('[design_a]\nlabel = "a"\nk_1 = "stiff"\n', r"design_a\.k_1 = 'stiff' is not allowed"),
        ('[design_a]\nk_1 = 1.0\n', r'design_a = .* expected a table of label = "text"'),
        ('[design_a]\nlabel = "a"\n', r"design_a sets no parameter"),
        ('[design_a]\nlabel = "a"\nk_b = 0.1\n', r"plant \(Mechanism.fmu\) has no parameter 'k_b'"),
    ],
)  # fmt: skip
def test_stabilize_designs_are_tables_of_the_fmus_parameters(tmp_path, designs, message):
    """[design_<tag>] tables of a label and any parameters the plant and the controller
    have; each error names the table and the key, before anything runs."""
    with pytest.raises(ConfigError, match=message):
        stabilize.run(stabilize_config(tmp_path, designs))
    assert not (tmp_path / "out").exists()


def test_two_designs_run_in_order_under_their_tags(tmp_path):
    path = stabilize_config(
        tmp_path,
        '[design_soft]\nlabel = "soft"\nk_2 = 0.9\n[design_J1]\nlabel = "J1"\n'
        f"k_1 = {OPTIMUM[0]!r}\nk_2 = {OPTIMUM[1]!r}\n",
    )
    config = stabilize.load_config(path, stabilize.SCHEMA, stabilize._check)
    assert list(stabilize.designs(config)) == ["soft", "J1"]
    assert stabilize.design_parameters(config) == ["k_2", "k_1"]


def test_figure_labels_come_from_the_variable_names():
    from pipeline.report.plots import axis_label

    assert axis_label("k_1", "N.m/rad") == "$k_1$ [Nm/rad]"
    assert axis_label("k_b", "N.m/rad") == "$k_b$ [Nm/rad]"  # the five-bar's, as before
    assert axis_label("m_tip", "kg") == "$m_{tip}$ [kg]"
    assert axis_label("x") == "$x$"


# ----------------------------------------------------------------------------- the co-design

#: configs/pendubot_codesign.toml's perturbed parameters and its plant settings
PENDUBOT_PERTURBED = ["m_1", "m_2", "m_tip", "Jc_1", "Jc_2", "k_1", "k_2"]
CODESIGN_U_MAX, CODESIGN_STEP, CODESIGN_PERIODS = 0.08, 1e-3, 3
#: a few open-loop designs (k_1, k_2, m_tip) the co-design's audit and first population start
#: from: the J1 optimum, the front's knee and pseudo-weight pick, a light and a stiff one
OPEN_LOOP_DESIGNS = [(*OPTIMUM, 0.05), (1.718, 0.631, 0.0091), (0.620, 0.960, 0.0455),
                     (1.0, 0.570, 0.0), (1.5, 2.0, 0.167)]  # fmt: skip


def codesign_config(tmp: Path, **tables) -> dict:
    """configs/pendubot_codesign.toml on a tiny budget, its open-loop front a few designs
    the ZeroDynamics FMU evaluates here."""
    from pipeline.fmi.fmu import FMU

    front = tmp / "open_loop_front.csv"
    if not front.is_file():
        zd = FMU(fmu("ZeroDynamics")).instantiate()
        lines = ["# a few open-loop designs", "k_1,k_2,m_tip,accuracy,energy,mass"]
        for k_1, k_2, m_tip in OPEN_LOOP_DESIGNS:
            out = zd.run({"k_1": k_1, "k_2": k_2, "m_tip": m_tip}, pm.TR,
                         ["accuracy", "energy", "mass"])  # fmt: skip
            lines.append(",".join(repr(float(v)) for v in (k_1, k_2, m_tip, *out)))
        front.write_text("\n".join(lines) + "\n")
    small = {
        "scenarios": {"count": 2},
        "audit": {"count": 4},
        "seeds": {"count": 3},
        "nsga2": {"pop_size": 6},
        "termination": {"n_gen": 2},
        "fresh": {"max_designs": 2},
        "figures": {"spreads": [0.05], "u_max": [CODESIGN_U_MAX]},
        "checkpoint": {"every": 0},
    }
    for table, values in tables.items():
        small[table] = {**small.get(table, {}), **values} if isinstance(values, dict) else values
    return config_of(
        "pendubot_codesign",
        tmp / "out",
        open_loop_front=str(front),
        plant_fmu=fmu("Mechanism"),
        controller_fmu=fmu("OrbitalStabilizer"),
        zero_dynamics_fmu=fmu("ZeroDynamics"),
        **small,
    )


@pytest.fixture(scope="module")
def codesign_run(tmp_path_factory):
    from pipeline.studies import _codesign_report, codesign

    tmp = tmp_path_factory.mktemp("pendubot_codesign")
    summary = codesign.run(toml_write.write(tmp / "codesign.toml", codesign_config(tmp)))
    return summary, _codesign_report.read_front(tmp / "out" / "front.csv")


def test_codesign_front_converges_on_every_scenario(codesign_run):
    """The structure is the pendubot's (k_1, k_2, m_tip), the scenarios perturb its names, and
    every front design converges on every perturbed plant."""
    summary, front = codesign_run
    assert list(front)[:7] == ["k_1", "k_2", "m_tip", "Qc_I", "Qc_e", "Qc_edot", "Rc"]
    assert summary["scenarios"]["perturbed_parameters"] == PENDUBOT_PERTURBED
    assert summary["scenarios"]["u_max"] == CODESIGN_U_MAX
    assert len(front["mass"]) >= 1
    assert np.all(front["converged"] == 1.0)
    assert np.all(front["worst_distance"] <= 0.05)
    # the moving mass m_1 + m_2 + m_tip
    assert front["mass"] == pytest.approx(pm.M1 + pm.M2 + front["m_tip"], rel=1e-15)
    assert set(summary["compromise"]) >= {"k_1", "k_2", "m_tip"}


def held_accuracy(t: np.ndarray, x: np.ndarray, xdot: np.ndarray) -> float:
    """The accuracy functional of the samples written out: the trapezoid over the samples in
    [0, T_r], the piece up to T_r linearly interpolated, the terminal errors from x and xdot
    interpolated at T_r (where r_x = x_c + A, r_xdot = 0)."""
    w = 2 * np.pi / pm.TR
    f = 100.0 * (x - pm.XC - pm.AMP * np.cos(w * t)) ** 2
    f += 100.0 * (xdot + pm.AMP * w * np.sin(w * t)) ** 2
    k = int(np.searchsorted(t, pm.TR, side="right")) - 1  # t[k] <= T_r < t[k + 1]
    a = (pm.TR - t[k]) / (t[k + 1] - t[k])
    f_end, x_end, xdot_end = (v[k] + a * (v[k + 1] - v[k]) for v in (f, x, xdot))
    inside = float(np.sum(0.5 * (f[1 : k + 1] + f[:k]) * np.diff(t[: k + 1])))
    terminal = 10.0 * (x_end - pm.XC - pm.AMP) ** 2 + 10.0 * xdot_end**2
    return inside + 0.5 * (f[k] + f_end) * (pm.TR - t[k]) + terminal


def test_codesign_front_design_resimulated_by_the_closed_loop(codesign_run):
    """A front design (the most accurate) run again through pipeline.cosim's ClosedLoop on the
    Python Master (the study runs the C step loop), the controller started afresh for every
    plant, the perturbation factors drawn here with numpy: accuracy_cl, energy_cl and
    worst_distance as front.csv's to 1e-9."""
    from pipeline.cosim.closed_loop import ClosedLoop, controller_parameters

    _, front = codesign_run
    row = {k: float(v[0]) for k, v in front.items()}
    structure = {n: row[n] for n in ("k_1", "k_2", "m_tip")}
    settings = {"r_y": pm.RY, "x_start": pm.XC + pm.AMP, "delay_compensation": CODESIGN_STEP / 2}
    settings.update({n: row[n] for n in ("Qc_I", "Qc_e", "Qc_edot", "Rc")})
    loop = ClosedLoop(fmu("Mechanism"), fmu("OrbitalStabilizer"))
    defaults = loop.plant_fmu.parameters
    factors = np.random.default_rng(2026).uniform(0.95, 1.05, (2, len(PENDUBOT_PERTURBED)))
    t_end = CODESIGN_PERIODS * row["T_q"]
    start = (pm.XC + pm.AMP + 0.002, pm.RY + 0.001, 0.0, 0.0)
    acc, energy, dist = [], [], []
    for f in factors:
        plant = {**structure, "u_max": CODESIGN_U_MAX}
        for name, fac in zip(PENDUBOT_PERTURBED, f, strict=True):
            plant[name] = (structure[name] if name in structure else defaults[name]) * fac
        r = loop.simulate(plant, controller_parameters(structure, settings), start, t_end,
                          CODESIGN_STEP)  # fmt: skip
        assert r.ok, r.failure
        t, s = r.series["time"], r.series
        acc.append(held_accuracy(t, s["x"], s["xdot"]))
        u = np.clip(s["u"][:-1], -CODESIGN_U_MAX, CODESIGN_U_MAX)
        energy.append(float(np.sum(u**2 * np.diff(t))))
        dist.append(float(np.max(s["dist"][t >= t[-1] - row["T_q"] - 1e-12])))  # last period
    loop.close()
    assert np.mean(acc) == pytest.approx(row["accuracy_cl"], rel=1e-9)
    assert np.mean(energy) == pytest.approx(row["energy_cl"], rel=1e-9)
    assert max(dist) == pytest.approx(row["worst_distance"], rel=1e-9)


@pytest.mark.parametrize(
    "scenarios, name",
    [
        ({"perturbed": ["m_1", "m_9", "k_1"]}, "m_9"),
        # without the list the scenarios perturb the five-bar's names
        ({"perturbed": None}, "m_3_ref"),
    ],
)
def test_codesign_refuses_a_perturbed_parameter_the_plant_lacks(tmp_path, scenarios, name):
    from pipeline.studies import codesign

    config = codesign_config(tmp_path)
    config["scenarios"].update(scenarios)
    if scenarios["perturbed"] is None:
        del config["scenarios"]["perturbed"]
    with pytest.raises(ConfigError, match=rf"scenarios\.perturbed names '{name}', but the plant "
                       rf"Mechanism \(.*\) has no parameter '{name}'"):  # fmt: skip
        codesign.load(toml_write.write(tmp_path / "bad.toml", config))
    assert not (tmp_path / "out").exists()
