"""The closed-loop co-design (`make codesign`): its costs, its reduction to the open loop,
its front recomputed by an independent loop, its claims on fresh plants, its config checks,
resume and Dask.

* `closed_loop_costs`: the accuracy functional from samples against SciPy's quad on a
  closed form (the trapezoid's O(h^2)), the held energy against a plain sum;
* the reduction: the nominal plant started on the orbit, no limit, the controller's
  accuracy over T_r and its energy over T_r approach the ZeroDynamics FMU's as the step
  shrinks (the hold error);
* a small study (module fixture): every front row recomputed by a plain fmpy loop written
  here (FMU2Slave, Gauss-Seidel, the controller instantiated afresh for every run, the
  factors drawn with numpy, the clipped u summed) to 1e-9; the front nondominated and
  feasible; the convergence claims on fresh scenarios; the same front through a Dask
  LocalCluster and after a resume from a simulated kill.
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmu_files import built
from scipy.integrate import quad

from pipeline.config import ConfigError
from pipeline.cosim import robust
from pipeline.cosim.closed_loop_costs import Task, accuracy, held_energy, last_period_max
from pipeline.cosim.robust import RobustSpec, design_runs, evaluate_design
from pipeline.fmi.rule import Rule
from pipeline.paths import fmu_path
from pipeline.studies import _codesign_report as report
from pipeline.studies import codesign


@pytest.fixture(scope="module", autouse=True)
def fmus_built() -> None:
    for name in ("Mechanism", "OrbitalStabilizer", "ZeroDynamics"):
        built(name, 2)


TASK = Task(x_c=-0.0125, amplitude=-0.011, T_r=0.4579, Q_x=100.0, Q_v=100.0, S_x=10.0, S_v=10.0)
DESIGN = {"k_b": 0.128323, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
CONTROLLER = (("r_y", 0.175), ("x_start", -0.0235), ("Qc_I", 100.0), ("Qc_e", 500.0),
              ("Qc_edot", 100.0), ("Rc", 1.0))  # fmt: skip
PERTURBED = ("m_1", "m_2", "m_3_ref", "m_4_ref", "Jc_1", "Jc_2", "Jc_3_ref", "Jc_4_ref",
             "k_b", "k_t")  # fmt: skip


# ----------------------------------------------------------------------------- the costs


def test_accuracy_from_samples_against_quad_on_a_closed_form():
    """x = r_x + a sin(3 t) + b: the integral by quad (1e-13) against the samples' trapezoid
    at h = 1e-3 and 1e-4, the error at least O(h^2)."""
    a, b = 2e-3, 5e-4

    def x(t):
        return TASK.reference(np.asarray(t))[0] + a * np.sin(3 * t) + b

    def xd(t):
        return TASK.reference(np.asarray(t))[1] + 3 * a * np.cos(3 * t)

    def running(t: float) -> float:
        return TASK.Q_x * (a * math.sin(3 * t) + b) ** 2 + TASK.Q_v * (3 * a * math.cos(3 * t)) ** 2

    exact = quad(running, 0.0, TASK.T_r, epsabs=0, epsrel=1e-13)[0]
    exact += TASK.S_x * (a * math.sin(3 * TASK.T_r) + b) ** 2
    exact += TASK.S_v * (3 * a * math.cos(3 * TASK.T_r)) ** 2
    errors = []
    for h in (1e-3, 1e-4):
        t = np.arange(0.0, 0.6 + h / 2, h)  # T_r is not a multiple of h: a partial interval
        errors.append(abs(accuracy(TASK, t, x(t), xd(t)) / exact - 1))
    # measured 3.7e-6 and 3.0e-9: at least second order (at 1e-4, T_r is a sample)
    assert errors[0] < 1e-5 and errors[1] < 1e-8
    assert errors[0] / errors[1] > 40
    # the horizon must reach T_r
    t = np.arange(0.0, 0.4, 1e-3)
    assert math.isnan(accuracy(TASK, t, x(t), xd(t)))


def test_held_energy_is_the_sum_over_the_steps():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 1001)
    u = rng.normal(size=1001)
    plain = sum(u[k] ** 2 * (t[k + 1] - t[k]) for k in range(1000))
    assert held_energy(t, u) == pytest.approx(plain, rel=1e-13)
    # a window cutting steps counts the parts inside
    part = sum(u[k] ** 2 * 1e-3 for k in range(100, 300)) + u[300] ** 2 * 0.5e-3
    assert held_energy(t, u, 0.1, 0.3005) == pytest.approx(part, rel=1e-12)
    assert last_period_max(t, np.arange(1001.0), 0.25) == 1000.0


# ----------------------------------------------------------------------------- one design


def spec(**kw) -> RobustSpec:
    names = tuple(DESIGN)
    base = RobustSpec(
        str(fmu_path("Mechanism")), str(fmu_path("OrbitalStabilizer")),
        str(fmu_path("ZeroDynamics")), names, (False,) * 4, names, CONTROLLER, (), (),
        (0.0, 0.0), 1e-3, 2, 1e-10, None, 0.0, True, 0.05,
        Rule(("accuracy_cl", "energy_cl", "mass")),
    )  # fmt: skip
    return replace(base, **kw)


def test_closed_loop_reduces_to_the_open_loop_as_the_step_shrinks():
    """Nominal plant from the orbit start, no limit: accuracy over T_r and energy over T_r
    against the ZeroDynamics FMU's; the hold error shrinks with the step (measured: accuracy
    2.2e-6 at 1 ms, 2.5e-7 at 0.25 ms with the half-step prediction)."""
    ol = robust._open_loop(spec(), DESIGN)
    acc, energy = [], []
    for h in (2e-3, 1e-3, 2.5e-4):
        run = design_runs(spec(step=h), DESIGN, keep_series=True).runs[0]
        s = run.series
        assert s is not None
        acc.append(abs(run.accuracy / ol["accuracy"] - 1))
        energy.append(
            abs(held_energy(s["time"], s["controller.u"], 0, TASK.T_r) / ol["energy"] - 1)
        )
    assert acc[0] > acc[1] > acc[2] and acc[2] < 1e-6, acc
    assert energy[0] > energy[1] > energy[2] and energy[2] < 1e-5, energy
    # and without the prediction the hold error is first order, yet shrinking
    plain = [
        abs(design_runs(spec(step=h, predict_half_step=False), DESIGN).runs[0].accuracy
            / ol["accuracy"] - 1)
        for h in (2e-3, 5e-4)
    ]  # fmt: skip
    assert plain[1] < plain[0] / 2


def test_the_fast_loop_and_the_python_master_give_the_same_design():
    """One design under perturbed plants with the limit binding: FastMaster and the Python
    Master, every output bitwise."""
    from pipeline.cosim.scenarios import draw

    s = spec(scenarios=draw(3, 5, 0.05, PERTURBED), start_offset=(0.002, 0.001), u_max=0.06)
    fast = evaluate_design(s, list(DESIGN.values()))
    slow = evaluate_design(replace(s, fast=False), list(DESIGN.values()))
    assert fast.values["saturated"] > 0  # the limit binds
    assert json.dumps(fast.values) == json.dumps(slow.values)
    assert fast.feasible == slow.feasible


def test_a_kept_controller_runs_like_a_restarted_one():
    s = spec(start_offset=(0.002, 0.001), u_max=0.08)
    master = robust.process_master(s)
    c = {**dict(CONTROLLER), "delay_compensation": 5e-4}
    master.instances["controller"].start(master.system.components["controller"].values(c))
    t_end = 2 * 0.4558305
    args = ({**DESIGN, "u_max": 0.08}, c, TASK, t_end, 0.4558305)
    kept = robust.run_scenario(s, master, *args, restart_controller=False, keep_series=True)
    fresh = robust.run_scenario(s, master, *args, restart_controller=True, keep_series=True)
    assert kept.series is not None and fresh.series is not None
    for k in kept.series:
        assert kept.series[k].tobytes() == fresh.series[k].tobytes(), k


@pytest.mark.parametrize(
    "offset, who", [((0.0, 0.01), "OrbitalStabilizer: doStep"), ((0.0, 0.02), "Mechanism: exit")]
)
def test_runs_the_fmus_end_early_make_the_design_infeasible_not_the_study_fail(offset, who):
    """A start the controller's range cannot hold (its doStep fails: the controller is
    started again for the next run) or the plant rejects: every run recorded as stopped,
    the design infeasible with the FMU's words."""
    from pipeline.cosim.scenarios import draw

    s = spec(start_offset=offset, scenarios=draw(2, 1, 0.05, PERTURBED))
    runs = design_runs(s, DESIGN).runs
    assert [r.completed for r in runs] == [False] * 3
    assert all(r.failure.startswith(who) and r.distance == math.inf for r in runs)
    e = evaluate_design(s, list(DESIGN.values()))
    assert e.ran and not e.feasible and e.values["worst_distance"] == math.inf
    assert e.values["converged"] == 0.0 and e.reason


def test_a_design_the_controller_rejects_is_infeasible_with_its_reason():
    e = evaluate_design(spec(), [0.0, 0.0, 0.02, 0.02])  # springs off: no centre to orbit
    assert not e.ran and not e.feasible
    assert e.reason.startswith("controller: ") and e.values["closed_loop_runs"] == 0
    assert e.kind  # the controller's failure category in words


# ----------------------------------------------------------------------------- a small study

SMALL = """
output = "{out}"
workers = {workers}
progress = false
open_loop_front = "{front}"
log10 = ["Qc_I", "Qc_e", "Qc_edot"]
[variables]
k_b = [0.0, 1.0]
k_t = [0.0, 1.0]
delta_b = [0.01, 0.03]
delta_t = [0.01, 0.03]
Qc_I = [1.0, 1e4]
Qc_e = [10.0, 1e5]
Qc_edot = [1.0, 1e4]
[scenarios]
count = 2
u_max = 0.1
[audit]
count = 5
[seeds]
count = 3
[nsga2]
pop_size = 6
[termination]
n_gen = 3
[fresh]
max_designs = 4
[figures]
spreads = [0.05]
u_max = [0.1]
[checkpoint]
every = 1
[dask]
scheduler = "{dask}"
"""

OPEN_LOOP_FRONT = [  # k_b, k_t, delta_b, delta_t, accuracy, energy, mass (the default front)
    (0.2405764555523, 0.0236892400407, 0.03, 0.03, 0.00150477536498, 0.000641950380251, 0.512),
    (0.1740350602408, 0.0030607904258, 0.0271639592042, 0.01, 0.00719114118515,
     0.000521533203962, 0.446692765424),
    (0.0652711239402, 0.0, 0.0175852163160, 0.01, 0.0585494067711, 0.000505654336301,
     0.391614993813),
    (0.128323, 0.0, 0.02, 0.02, 0.01544346401, 0.00050714529924, 0.43),
    (0.0144319754028, 7.4e-7, 0.0108187469485, 0.0278649443609, 0.456609840499,
     4.36436785673e-05, 0.396476908638),
]  # fmt: skip


def write_small(tmp: Path, name: str, workers: int = 2, dask: str = "") -> Path:
    front = tmp / "open_loop_front.csv"
    if not front.is_file():
        lines = [
            "# a few designs of the open-loop front",
            "k_b,k_t,delta_b,delta_t,accuracy,energy,mass",
        ]
        lines += [",".join(repr(v) for v in row) for row in OPEN_LOOP_FRONT]
        front.write_text("\n".join(lines) + "\n")
    path = tmp / f"{name}.toml"
    path.write_text(SMALL.format(out=tmp / name, workers=workers, front=front, dask=dask))
    return path


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("codesign")
    path = write_small(tmp, "run")
    summary = codesign.run(path)
    return {
        "tmp": tmp,
        "path": path,
        "summary": summary,
        "front": report.read_front(tmp / "run" / "front.csv"),
    }


FRONT_COLUMNS = [
    "k_b", "k_t", "delta_b", "delta_t", "Qc_I", "Qc_e", "Qc_edot", "Rc", "accuracy_cl",
    "energy_cl", "mass", "converged", "worst_distance", "u_peak", "saturated", "accuracy",
    "energy", "nominal_energy_cl", "nominal_distance",
]  # fmt: skip


def test_the_front_has_the_columns_and_the_summary_the_scenarios(small):
    front, summary = small["front"], small["summary"]
    assert list(front)[: len(FRONT_COLUMNS)] == FRONT_COLUMNS
    assert len(front["mass"]) >= 1
    sc = summary["scenarios"]
    for key in ("count", "seed", "spread", "perturbed_parameters", "start_offset", "step",
                "periods", "u_max", "delay_compensation", "converged_distance"):  # fmt: skip
        assert key in sc, key
    assert sc["perturbed_parameters"] == list(PERTURBED)
    assert sc["delay_compensation"] == pytest.approx(5e-4)
    # 6 designs a generation, 3 generations, the audit's 5: every design 3 runs unless the
    # controller rejected it
    assert 0 < summary["closed_loop_runs"] <= 3 * (6 * 3 + 5)
    assert summary["wall_s"] > 0
    # every front design is feasible and none dominates another
    assert np.all(front["converged"] == 1.0)
    assert np.all(front["worst_distance"] <= 0.05)
    f = np.column_stack([front[o] for o in ("accuracy_cl", "energy_cl", "mass")])
    for i in range(len(f)):
        others = np.delete(f, i, axis=0)
        assert not np.any(np.all(others <= f[i], axis=1) & np.any(others < f[i], axis=1))


def plain_loop(plant_dir, ctrl_dir, plant: dict, ctrl: dict, t_end: float, h: float) -> dict:
    """The closed loop written out with fmpy alone: Gauss-Seidel with a zero-order hold, the
    controller instantiated and designed afresh, the initial exchange as one feedthrough
    pass (the controller evaluated at the plant's start)."""
    out = {}
    md = {d: read_model_description(d) for d in (plant_dir, ctrl_dir)}
    vr = {d: {v.name: v.valueReference for v in md[d].modelVariables} for d in md}
    slaves = {}
    for d, params in ((plant_dir, plant), (ctrl_dir, ctrl)):
        m = md[d]
        s = FMU2Slave(guid=m.guid, unzipDirectory=d, modelIdentifier=m.coSimulation.modelIdentifier,
                      instanceName="plain")  # fmt: skip
        s.instantiate()
        s.setupExperiment(tolerance=1e-10, startTime=0.0)  # both FMUs' default
        s.enterInitializationMode()
        s.setReal([vr[d][k] for k in params], list(params.values()))
        s.exitInitializationMode()
        slaves[d] = s
    p, c = slaves[plant_dir], slaves[ctrl_dir]
    meas = ["x", "y", "xdot", "ydot"]
    n = round(t_end / h)
    h = t_end / n
    xs, xds, us, ds = [], [], [], []
    t_now = 0.0  # the communication time summed step by step, as an importer keeps it
    y = p.getReal([vr[plant_dir][k] for k in meas])
    c.setReal([vr[ctrl_dir][k] for k in meas], y)
    u, d = c.getReal([vr[ctrl_dir]["u"], vr[ctrl_dir]["dist"]])
    for k in range(n + 1):
        xs.append(y[0])
        xds.append(y[2])
        us.append(u)
        ds.append(d)
        if k == n:
            break
        p.setReal([vr[plant_dir]["u"]], [u])
        p.doStep(t_now, h)
        y = p.getReal([vr[plant_dir][k2] for k2 in meas])
        c.setReal([vr[ctrl_dir][k2] for k2 in meas], y)
        c.doStep(t_now, h)
        t_now += h
        u, d = c.getReal([vr[ctrl_dir]["u"], vr[ctrl_dir]["dist"]])
    t = np.arange(n + 1) * h
    out.update(t=t, x=np.array(xs), xdot=np.array(xds), u=np.array(us), dist=np.array(ds))
    for s in (p, c):
        s.terminate()
        s.freeInstance()
    return out


def trapezoid_accuracy(t, x, xd) -> float:
    """The accuracy functional written out again: trapezoid on the samples inside [0, T_r],
    the piece up to T_r and the terminal values by linear interpolation."""
    w = 2 * math.pi / TASK.T_r
    f = [TASK.Q_x * (x[k] - TASK.x_c - TASK.amplitude * math.cos(w * t[k])) ** 2
         + TASK.Q_v * (xd[k] + TASK.amplitude * w * math.sin(w * t[k])) ** 2
         for k in range(len(t))]  # fmt: skip
    total, k = 0.0, 0
    while t[k + 1] <= TASK.T_r:
        total += 0.5 * (f[k] + f[k + 1]) * (t[k + 1] - t[k])
        k += 1
    a = (TASK.T_r - t[k]) / (t[k + 1] - t[k])
    f_end = f[k] + a * (f[k + 1] - f[k])
    total += 0.5 * (f[k] + f_end) * (TASK.T_r - t[k])
    x_end, xd_end = x[k] + a * (x[k + 1] - x[k]), xd[k] + a * (xd[k + 1] - xd[k])
    e1 = x_end - TASK.x_c - TASK.amplitude * math.cos(w * TASK.T_r)
    e2 = xd_end + TASK.amplitude * w * math.sin(w * TASK.T_r)
    return total + TASK.S_x * e1**2 + TASK.S_v * e2**2


def test_front_rows_recomputed_by_a_plain_fmpy_loop(small, tmp_path):
    """Up to three front rows, every scenario run again by `plain_loop` (nothing of the
    pipeline's co-simulation): the objectives and the convergence columns to 1e-9."""
    front = small["front"]
    dirs = {}
    for name in ("Mechanism", "OrbitalStabilizer"):
        dirs[name] = str(tmp_path / name)
        extract(str(fmu_path(name)), unzipdir=dirs[name])
    plant_defaults = {
        v.name: float(v.start)
        for v in read_model_description(dirs["Mechanism"]).modelVariables
        if v.causality == "parameter"
    }
    factors = np.random.default_rng(2026).uniform(0.95, 1.05, (2, len(PERTURBED)))
    step, t_q_periods = 1e-3, 3
    for i in range(min(3, len(front["mass"]))):
        row = {k: float(front[k][i]) for k in FRONT_COLUMNS}
        ctrl = {"k_b": row["k_b"], "k_t": row["k_t"], "delta_b": row["delta_b"],
                "delta_t": row["delta_t"], "r_y": 0.175, "x_start": -0.0235,
                "Qc_I": row["Qc_I"], "Qc_e": row["Qc_e"], "Qc_edot": row["Qc_edot"],
                "Rc": row["Rc"], "delay_compensation": step / 2}  # fmt: skip
        t_end = t_q_periods * float(front["T_q"][i])
        start = {"x_start": -0.0235 + 0.002, "y_start": 0.175 + 0.001}
        runs = []
        for f in (np.ones(len(PERTURBED)), *factors):
            plant = {k: row[k] for k in ("k_b", "k_t", "delta_b", "delta_t")}
            for name, fac in zip(PERTURBED, f, strict=True):
                plant[name] = (plant[name] if name in plant else plant_defaults[name]) * fac
            plant.update(start, u_max=0.1)
            runs.append(plain_loop(dirs["Mechanism"], dirs["OrbitalStabilizer"], plant, ctrl,
                                   t_end, step))  # fmt: skip
        acc = [trapezoid_accuracy(r["t"], r["x"], r["xdot"]) for r in runs]
        energy = [float(np.sum(np.clip(r["u"][:-1], -0.1, 0.1) ** 2) * (r["t"][1] - r["t"][0]))
                  for r in runs]  # fmt: skip
        dist = [float(np.max(r["dist"][r["t"] >= r["t"][-1] - t_end / 3 - 1e-12])) for r in runs]
        assert np.mean(acc[1:]) == pytest.approx(row["accuracy_cl"], rel=1e-9)
        assert np.mean(energy[1:]) == pytest.approx(row["energy_cl"], rel=1e-9)
        assert energy[0] == pytest.approx(row["nominal_energy_cl"], rel=1e-9)
        assert max(dist[1:]) == pytest.approx(row["worst_distance"], rel=1e-9)
        assert dist[0] == pytest.approx(row["nominal_distance"], rel=1e-9)
        assert max(float(np.max(np.abs(r["u"][:-1]))) for r in runs) == pytest.approx(
            row["u_peak"], rel=1e-12
        )


def test_convergence_holds_on_fresh_scenarios(small):
    fresh = small["summary"]["fresh_scenarios"]
    assert fresh["seed"] == 2027 and fresh["designs"] >= 1
    assert fresh["runs"] == 2 * fresh["designs"]
    assert fresh["converged_share"] >= 0.9


def test_the_outputs_are_written(small):
    out = small["tmp"] / "run"
    for name in ("front.csv", "picks.json", "summary.json", "open_loop_in_closed_loop.csv",
                 "fronts.png", "compromise_scenarios.png", "robustness_cost.png"):  # fmt: skip
        assert (out / name).is_file(), name
    audit = small["summary"]["audit"] if "audit" in small["summary"] else None
    assert audit is None or audit["designs"] == 5


def test_resume_after_a_kill_gives_the_same_front(small, monkeypatch):
    """Killed in NSGA-II's second generation (the evaluator's third call: audit, generation
    1, generation 2): the checkpoint of generation 1 resumes to the uninterrupted front."""
    tmp = small["tmp"]
    path = write_small(tmp, "resumed")
    calls = {"n": 0}
    original = codesign.RobustEvaluator.evaluate_many

    def interrupt(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt("simulated kill")
        return original(self, *args, **kwargs)

    monkeypatch.setattr(codesign.RobustEvaluator, "evaluate_many", interrupt)
    with pytest.raises(KeyboardInterrupt):
        codesign.run(path)
    monkeypatch.setattr(codesign.RobustEvaluator, "evaluate_many", original)
    with np.load(tmp / "resumed" / "checkpoint.npz", allow_pickle=False) as npz:
        assert json.loads(npz["meta"].tobytes())["state"]["generation"] == 1
    summary = codesign.run(path, resume=True)
    front = report.read_front(tmp / "resumed" / "front.csv")
    assert list(front) == list(small["front"])
    for k in front:
        assert front[k].tobytes() == small["front"][k].tobytes(), k
    assert summary["closed_loop_runs"] == small["summary"]["closed_loop_runs"]


def test_dask_gives_the_same_front(small):
    pytest.importorskip("distributed")
    tmp = small["tmp"]
    path = write_small(tmp, "dask", dask="local")
    summary = codesign.run(path)
    assert summary["evaluated_on"] == "dask local (2 workers)"
    assert small["summary"]["evaluated_on"] == "fork pool (2 workers)"
    front = report.read_front(tmp / "dask" / "front.csv")
    for k in front:
        assert front[k].tobytes() == small["front"][k].tobytes(), k
    shutil.rmtree(tmp / "dask", ignore_errors=True)


# ----------------------------------------------------------------------------- config


@pytest.mark.parametrize(
    "edit, words",
    [
        (('zero_dynamics_fmu = ""', 'plant_fmu = "{zd}"'), "has no 'u_max'"),
        (("[variables]", "[variables]\nfoo = [0.0, 1.0]"), "variables.foo"),
        (("Qc_I = [1.0, 1e4]", "Qc_I = [0.0, 1e4]"), "log10-searched"),
        (("count = 5", "count = 2"), "seeds.count = 3 must be <= audit.count = 2"),
        (("u_max = 0.1\n[audit]", "u_max = -1.0\n[audit]"), "scenarios.u_max"),
        (
            ("u_max = 0.1\n[audit]", 'u_max = 0.1\nperturbed = ["m_1", "k_b", "m_1"]\n[audit]'),
            "scenarios.perturbed names 'm_1' twice",
        ),
        (
            ("[figures]", '[figures]\ntitle_structure = ["Qc_I"]'),
            "figures.title_structure names 'Qc_I', which is not a structure variable",
        ),
    ],
)
def test_a_bad_config_is_refused_before_anything_runs(tmp_path, edit, words):
    path = write_small(tmp_path, "bad")
    text = path.read_text()
    old, new = edit
    if old not in text:
        text = text.replace("progress = false", "progress = false\n" + old)
    text = text.replace(old, new.format(zd=fmu_path("ZeroDynamics")), 1)
    path.write_text(text)
    with pytest.raises(ConfigError, match=words.replace("(", r"\(").replace("[", r"\[")):
        codesign.load(path)
    assert not (tmp_path / "bad").exists()
