"""`make bench` part 5: one plant + controller run (Mechanism, OrbitalStabilizer; 5 periods
at 1 ms, delay compensation 0 and h/2): the Python Master against the FastMaster (its step
loop in C, pipeline/cosim/fast_loop.c) on today's FMUs, the FastMaster with the controller
kept (the co-design's way), the FMUs' own share (the C loop's per-call times), and the
Master on the FMUs of CLOSED_LOOP_REV (issue 21's "today"; built from git into
build/bench/issue-<rev>, skipped without that history). The co-simulation modules are
imported where they run, so the other parts do not need the C step loop built."""

from __future__ import annotations

import statistics
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pipeline.paths import ROOT, fmu_path

if TYPE_CHECKING:
    from pipeline.cosim.fast_loop import FastMaster
    from pipeline.cosim.system import Master

# the closed-loop FMUs when issue 21 (the co-design) was filed
CLOSED_LOOP_REV = "16d05f9e985129e5f8e803f7bd4ab3854fa26090"
CLOSED_LOOP_DIR = ROOT / "build" / "bench" / f"issue-{CLOSED_LOOP_REV[:7]}"
LOOP_MODELS = ("Mechanism", "OrbitalStabilizer")
LOOP_DESIGN = {"k_b": 0.128323, "k_t": 0.0, "delta_b": 0.02, "delta_t": 0.02}
LOOP_CONTROLLER = {"r_y": 0.175, "x_start": -0.0235, "Qc_I": 100.0, "Qc_e": 500.0,
                   "Qc_edot": 100.0, "Rc": 1.0}  # fmt: skip
LOOP_START = {"x_start": -0.0235 + 0.002, "y_start": 0.175 + 0.001, "xdot_start": 0.0,
              "ydot_start": 0.0}  # fmt: skip
LOOP_T_Q, LOOP_PERIODS, LOOP_STEP, LOOP_TOLERANCE = 0.4558305, 5, 1e-3, 1e-10

# a way to run the loop: the master's class, its FMUs, whether the controller is kept
Way = tuple["type[Master]", Mapping[str, Path], bool]


def loop_ways(issue_fmus: Mapping[str, Path] | None) -> dict[str, Way]:
    from pipeline.cosim.fast_loop import FastMaster
    from pipeline.cosim.system import Master

    today = {m: fmu_path(m) for m in LOOP_MODELS}
    ways: dict[str, Way] = {
        "master": (Master, today, False),
        "fast": (FastMaster, today, False),
        "fast, controller kept": (FastMaster, today, True),
    }
    if issue_fmus:
        ways[f"master at {CLOSED_LOOP_REV[:7]}"] = (Master, issue_fmus, False)
    return ways


def start_masters(
    ways: Mapping[str, Way], controller: Mapping[str, float], record: Sequence[str] | None
) -> dict[str, Master]:
    """One master per way; where the controller is kept, started once, outside the timing."""
    from pipeline.cosim.closed_loop import closed_loop_system

    masters = {}
    for way, (cls, fmus, kept) in ways.items():
        system = closed_loop_system(fmus["Mechanism"], fmus["OrbitalStabilizer"])
        if record is not None:
            system = system.recording(list(record))
        masters[way] = cls(system)
        if kept:  # the controller's initialisation, once, outside the timing
            masters[way].start({"controller": controller})
    return masters


def timed_runs(
    masters: Mapping[str, Master], ways: Mapping[str, Way], plant: Mapping[str, float],
    controller: Mapping[str, float], runs: int, t_end: float,
) -> tuple[dict[str, list[float]], dict[str, list[float]], dict[str, Any]]:  # fmt: skip
    """Per way the seconds of each whole run (start + steps) and of its steps alone, the
    ways alternating run by run; and each way's last result."""
    whole: dict[str, list[float]] = {way: [] for way in ways}
    steps: dict[str, list[float]] = {way: [] for way in ways}
    results = {}
    for _ in range(runs):
        for way, master in masters.items():
            keep = ("controller",) if ways[way][2] else ()
            parameters = {"plant": plant} if keep else {"plant": plant, "controller": controller}
            started = time.perf_counter()
            master.start(parameters, {"plant": LOOP_TOLERANCE}, keep=keep)
            between = time.perf_counter()
            results[way] = master.simulate(t_end, LOOP_STEP)
            done = time.perf_counter()
            whole[way].append(done - started)
            steps[way].append(done - between)
    return whole, steps, results


def fmu_share(
    fast: FastMaster, plant: Mapping[str, float], controller: Mapping[str, float],
    t_end: float, n: int,
) -> dict[str, Any]:  # fmt: skip
    """The FMUs' own share: one more FastMaster run with the C loop timing each call."""
    fast.time_calls = True
    fast.start({"plant": plant, "controller": controller}, {"plant": LOOP_TOLERANCE})
    started = time.perf_counter()
    fast.simulate(t_end, LOOP_STEP)
    simulate_s = time.perf_counter() - started
    calls = fast.call_seconds
    return {
        "fmu_calls_per_step_us": 1e6 * calls.sum() / n,
        "fmu_calls_per_step_us_by_call": {
            comp: dict(zip(("set", "doStep", "get"), (1e6 * calls[i] / n).tolist(), strict=True))
            for i, comp in enumerate(("plant", "controller"))
        },
        "c_loop_per_step_us": 1e6 * fast.loop_seconds / n,
        "c_loop_overhead_per_step_us": 1e6 * (fast.loop_seconds - calls.sum()) / n,
        "python_around_the_loop_per_run_us": 1e6 * (simulate_s - fast.loop_seconds),
    }


def per_way(
    ways: Mapping[str, Way], whole: Mapping[str, list[float]], steps: Mapping[str, list[float]],
    results: Mapping[str, Any], n: int,
) -> dict[str, dict[str, Any]]:  # fmt: skip
    """Each way's median and least times; a RuntimeError unless the FastMaster's results are
    bitwise the Master's."""
    ref = results["master"]
    same = {
        way: bool(r.ok == ref.ok and all(r[k].tobytes() == ref[k].tobytes() for k in ref.series))
        for way, r in results.items()
    }
    if not ref.ok or not (same["fast"] and same["fast, controller kept"]):
        raise RuntimeError(f"closed loop: the FastMaster is not the Master bitwise: {same}")
    return {
        way: {
            "whole_run_median_s": statistics.median(whole[way]),
            "whole_run_least_s": min(whole[way]),
            "steps_median_s": statistics.median(steps[way]),
            "steps_least_s": min(steps[way]),
            "per_step_us": 1e6 * statistics.median(steps[way]) / n,
            "bitwise_the_master_today": same[way],
        }
        for way in ways
    }


def master_ratios(ways: Mapping[str, Way], per: Mapping[str, Any]) -> dict[str, float]:
    """Each Python Master against each FastMaster way, the whole run and the steps."""
    from pipeline.cosim.fast_loop import FastMaster
    from pipeline.cosim.system import Master

    return {
        f"{slow}/{quick_way}, {part}": per[slow][key] / per[quick_way][key]
        for slow in ways
        if ways[slow][0] is Master
        for quick_way in ways
        if ways[quick_way][0] is FastMaster
        for part, key in (("whole run", "whole_run_median_s"), ("steps", "steps_median_s"))
    }


def print_compensation(
    compensation: float, per: Mapping[str, Any], share: Mapping[str, Any],
    ratios: Mapping[str, float],
) -> None:  # fmt: skip
    print(f"delay compensation {compensation:g} s:")
    print(f"  {'way':30s} {'whole run ms':>12s} {'steps ms':>9s} {'us/step':>8s}  bitwise")
    for way, p in per.items():
        print(
            f"  {way:30s} {1e3 * p['whole_run_median_s']:12.1f} "
            f"{1e3 * p['steps_median_s']:9.1f} {p['per_step_us']:8.1f}  "
            f"{p['bitwise_the_master_today']}"
        )
    print(
        f"  the FMUs' own calls {share['fmu_calls_per_step_us']:.1f} us/step (plant doStep "
        f"{share['fmu_calls_per_step_us_by_call']['plant']['doStep']:.1f}, controller doStep "
        f"{share['fmu_calls_per_step_us_by_call']['controller']['doStep']:.1f}); the C loop "
        f"adds {share['c_loop_overhead_per_step_us']:.2f} us/step, the Python around it "
        f"{share['python_around_the_loop_per_run_us']:.0f} us/run"
    )
    for name, value in ratios.items():
        print(f"  {name:52s} {value:6.2f}")


def closed_loop(
    quick: bool, issue_fmus: Mapping[str, Path] | None, record: Sequence[str] | None = None
) -> dict[str, Any]:
    """Per way (master, FMUs, controller restarted or kept) and delay compensation: the
    median and least over runs of the whole run (start + steps) and of the steps alone
    (simulate), the ways alternating run by run; the results must be bitwise the Master's.
    `record`: what the loop records (None: the closed loop's 18 signals, as `make stabilize`
    records them; the co-design records 4)."""
    from pipeline.cosim.fast_loop import FastMaster

    ways = loop_ways(issue_fmus)
    t_end = LOOP_PERIODS * LOOP_T_Q
    n = round(t_end / LOOP_STEP)
    h = t_end / n
    plant = {**LOOP_DESIGN, **LOOP_START}
    what = f"recording {', '.join(record)}" if record else "recording the closed loop's signals"
    print(
        f"\n5. one closed-loop run: {LOOP_PERIODS} periods of {LOOP_T_Q} s at {LOOP_STEP:g} s "
        f"({n} steps), plant tolerance {LOOP_TOLERANCE:g}, {what} ...",
        flush=True,
    )
    runs = 5 if quick else 21
    out: dict[str, Any] = {
        "steps": n,
        "step_s": h,
        "runs": runs,
        "timing": "median (and least) over runs, the ways alternating run by run",
        "fmus": {k: {m: str(p) for m, p in f.items()} for k, (_, f, _) in ways.items()},
    }
    for compensation in (0.0, h / 2):
        controller = {**LOOP_DESIGN, **LOOP_CONTROLLER, "delay_compensation": compensation}
        masters = start_masters(ways, controller, record)
        whole, steps, results = timed_runs(masters, ways, plant, controller, runs, t_end)
        fast = masters["fast"]
        assert isinstance(fast, FastMaster)
        share = fmu_share(fast, plant, controller, t_end, n)
        for master in masters.values():
            master.close()
        per = per_way(ways, whole, steps, results, n)
        ratios = master_ratios(ways, per)
        key = f"delay_compensation={compensation:g}"
        out[key] = {"ways": per, "fmu_share": share, "ratios": ratios}
        print_compensation(compensation, per, share, ratios)
    issue = f"master at {CLOSED_LOOP_REV[:7]}"
    slow = issue if issue_fmus else "master"
    # the issue's target: one closed-loop run as the co-design makes it (the plant started,
    # the controller kept from its one design per design) against the Python Master's steps
    # (the issue quoted the controller's design apart, 22 ms per design); the worse of the two
    # delay compensations. The whole runs with the controller restarted are in the ratios.
    out["target_ratio_value"] = min(
        out[k]["ways"][slow]["steps_median_s"]
        / out[k]["ways"]["fast, controller kept"]["whole_run_median_s"]
        for k in out
        if k.startswith("delay")
    )
    out["target_against"] = f"{slow}, steps / fast, controller kept, whole run"
    return out
