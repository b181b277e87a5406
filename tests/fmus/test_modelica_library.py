"""The Modelica library as a library: its layout, its annotations, a second parser (pymoca)
and its declarations held against the FMUs' model descriptions, so the two cannot drift.

The drift test reads the built FMUs' modelDescription.xml (fmpy) and the Modelica
declarations (the public interface from pymoca's parse tree, the attributes of the flattened
model from rumoca, and from pymoca's flattened model as a second reading) and compares every
variable: name, causality, type, default (start), unit, min, max.

Units: the FMUs keep the unit names of fmus/core/describe.c ("1/m2", "1/s2", "kg.m2"), the
library writes the MSL's style ("m-2", "s-2", "kg.m2"). Both are unit expressions of the
Modelica Language Specification (sec. 19.1); they match when their exponents of the base
units (kg, m, s, rad; N = kg.m.s-2, J = N.m) are equal. An FMU variable without a unit
matches a Modelica unit "" or "1" (dimensionless). tests/support/modelica_interface.unit_dimensions
reads them, and the test checks that reading against the FMUs' own UnitDefinitions.
"""

from __future__ import annotations

from pathlib import Path

import modelica_interface as mi
import numpy as np
import pytest
import rumoca
from fmpy import read_model_description
from fmu_files import built

from pipeline.crosstools import modelica as mo

# The Modelica model of each FMU (MechanismMinimalForm has the plant's interface too).
COUNTERPARTS = {
    "Mechanism": "Mechanism",
    "MechanismMinimalForm": "Mechanism",
    "ZeroDynamics": "ZeroDynamics",
    "OrbitalStabilizerInterface": "OrbitalStabilizer",
}

# FMU-only variables, each with why the Modelica model does not have it. Everything else
# present on one side only fails the test.
FMU_ONLY = {
    # the independent variable of every FMU
    **{(fmu, "time"): "the independent variable" for fmu in set(COUNTERPARTS.values())},
    # OrbitalStabilizer's diagnostics of the Riccati solution and of the target orbit: an
    # implementation detail of the C controller, not part of the interface a Modelica
    # implementation must provide
    **{
        ("OrbitalStabilizer", name): "controller diagnostic"
        for name in [
            "tau_0", "v", "x_orbit", "xdot_orbit", "g_e", "g_edot", "g_v", "alpha",
            *(f"P{t}_{ij}" for t in ("", "0") for ij in ("11", "12", "13", "22", "23", "33")),
            "P_min_eig", "riccati_residual", "riccati_passes", "floquet_max_abs",
            *(f"floquet_{k}_{part}" for k in (1, 2, 3) for part in ("re", "im")),
            "t_turn", "x_turn", "Delta_1", "Delta_2", "Omega", "x0",
        ]
    },
    # ZeroDynamics' diagnostics of its own integration: the margins it reached (exact minima
    # over the swept x interval) and the peak torque (refined on its dense output)
    **{
        ("ZeroDynamics", name): "integration diagnostic"
        for name in ["tau_peak", "alpha_margin", "dyad_margin", "estimated_error"]
    },
    # the FMU accepts a design by its own estimate of its error (issue 20); a Modelica tool
    # runs the model under its own error control
    ("ZeroDynamics", "accept_error"): "acceptance by the FMU's error estimate",
}  # fmt: skip


# Outputs whose Modelica type carries the MSL's bound (SI.Mass has min = 0); the FMUs
# declare no range on any output.
MSL_OUTPUT_BOUNDS = {("ZeroDynamics", n): ("min", 0.0) for n in ("mass", "m3", "m4")}

COMPUTED_DEFAULT_RTOL = 1e-12  # rest angles from the inverse kinematics, against %.17g


def fmu_variables(fmu: str) -> tuple[dict, dict]:
    md = read_model_description(str(built(fmu, 2)))
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    return {v.name: v for v in md.modelVariables}, units


def bound(value: object, default: float) -> float:
    return default if value in (None, "") else float(value)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def declarations(tmp_path_factory) -> dict[str, dict[str, mi.Declaration]]:
    out = {}
    for model in COUNTERPARTS:
        decl = mi.rumoca_declarations(model)
        missing = [d.name for d in decl.values() if d.causality != "output" and d.start is None]
        folder = tmp_path_factory.mktemp(model)
        values = mi.evaluate_defaults(model, missing, folder) if missing else {}
        out[model] = {
            name: mi.Declaration(**{**d.__dict__, "start": values.get(name, d.start)})
            for name, d in decl.items()
        }
    return out


@pytest.mark.parametrize("model", sorted(COUNTERPARTS))
def test_modelica_declarations_match_the_fmu_model_description(model, declarations):
    fmu = COUNTERPARTS[model]
    fmu_vars, _ = fmu_variables(fmu)
    decl = declarations[model]
    only_fmu = {n for n in fmu_vars if n not in decl and (fmu, n) not in FMU_ONLY}
    only_modelica = set(decl) - set(fmu_vars)
    assert not only_fmu, f"{fmu} FMU variables missing in {model}: {sorted(only_fmu)}"
    assert not only_modelica, f"{model} variables missing in the {fmu} FMU: {sorted(only_modelica)}"
    stale = {n for (f, n) in FMU_ONLY if f == fmu and n in decl}
    assert not stale, f"allow-listed as FMU-only but declared in {model}: {sorted(stale)}"

    problems = []
    for name, d in sorted(decl.items()):
        v = fmu_vars[name]
        unit_fmu, unit_mo = v.unit or "", d.unit
        if mi.unit_dimensions(unit_fmu) != mi.unit_dimensions(unit_mo):
            problems.append(f"{name}: unit {unit_fmu!r} (FMU) vs {unit_mo!r} (Modelica)")
        if (v.causality, v.type) != (d.causality, d.type):
            problems.append(f"{name}: {v.causality} {v.type} (FMU) vs {d.causality} {d.type}")
        low, high = bound(v.min, -np.inf), bound(v.max, np.inf)
        extra = MSL_OUTPUT_BOUNDS.get((fmu, name))
        if extra is not None:
            assert v.min is None and extra == ("min", d.min), f"{name}: MSL bound changed"
            low = d.min
        if (low, high) != (d.min, d.max):
            problems.append(f"{name}: range [{low}, {high}] (FMU) vs [{d.min}, {d.max}]")
        if d.causality == "output":
            assert v.start is None, f"{name}: the FMU gives an output a start value"
            continue
        start = float(v.start)
        if d.start is None or not np.isclose(d.start, start, rtol=COMPUTED_DEFAULT_RTOL, atol=0):
            problems.append(f"{name}: default {start!r} (FMU) vs {d.start!r} (Modelica)")
    assert not problems, f"{model} vs the {fmu} FMU:\n" + "\n".join(problems)


def test_every_literal_default_is_exactly_the_fmus(declarations):
    """Defaults written as numbers are the FMUs' doubles bit for bit (the rest angles are
    computed and agree to 1e-12; measured: 3e-16 rad)."""
    for model, fmu in COUNTERPARTS.items():
        fmu_vars, _ = fmu_variables(fmu)
        literal = mi.pymoca_declarations(model)
        for name, d in literal.items():
            if d.causality != "output" and d.start is not None:
                assert d.start == float(fmu_vars[name].start), f"{model}.{name}"
        computed = {n for n, d in literal.items() if d.causality != "output" and d.start is None}
        assert computed == {"theta4_rest", "q4_rest"}


def test_the_unit_reading_agrees_with_the_fmus_unit_definitions():
    seen = set()
    for fmu in set(COUNTERPARTS.values()):
        _, units = fmu_variables(fmu)
        for name, base in units.items():
            expected = {k: getattr(base, k) for k in ("kg", "m", "s", "rad") if getattr(base, k)}
            assert mi.unit_dimensions(name) == expected, name
            seen.add(name)
    assert {"N.m/rad", "kg.m2", "1/m2", "1/(N2.m2.s)", "1/s2"} <= seen
    assert mi.unit_dimensions("N-2.m-2.s-1") == mi.unit_dimensions("1/(N2.m2.s)")
    assert mi.unit_dimensions("s2.m-2") == {"s": 2, "m": -2} != mi.unit_dimensions("s.m-2")
    for bad in ("N.m/rad/s", "1/N.m", "furlong", "m^2"):
        with pytest.raises(ValueError):
            mi.unit_dimensions(bad)


def test_the_costs_are_dimensionless_with_the_library_units(declarations):
    """J1 = int (Q_x eps1^2 + Q_v eps2^2) dt + S_x eps1^2 + S_v eps2^2 + R int tau^2 dt and
    J2 = J1 + L (delta - delta_min)^2: every term in the unit of J1 (1)."""
    d = {n: mi.unit_dimensions(v.unit) for n, v in declarations["ZeroDynamics"].items()}
    m, s, m_s = {"m": 1}, {"s": 1}, {"m": 1, "s": -1}

    def times(*units):
        out: dict = {}
        for u in units:
            out = mi._combine(out, u, 1)
        return out

    eps1_sq, eps2_sq = times(m, m), times(m_s, m_s)
    terms = {
        "Q_x": times(d["Q_x"], eps1_sq, s),
        "Q_v": times(d["Q_v"], eps2_sq, s),
        "S_x": times(d["S_x"], eps1_sq),
        "S_v": times(d["S_v"], eps2_sq),
        "R": times(d["R"], d["energy"]),
        "L_b": times(d["L_b"], d["delta_b"], d["delta_b"]),
    }
    assert terms == dict.fromkeys(terms, {})
    assert d["J1"] == d["J2"] == d["accuracy"] == {}


# ---------------------------------------------------------------------------------------
# experiments


SIMULABLE = ["ZeroDynamics"] + [c.model for c in mo.FMU_COMPARISONS if c.model != "ZeroDynamics"]


def test_every_simulable_model_has_an_experiment_and_is_compared_with_an_fmu():
    concrete = {n for n, c in mo.classes().items() if not c.partial and not n.startswith("Icons.")}
    with_inputs = {"Mechanism", "MechanismMinimalForm"}  # rumoca cannot simulate these
    assert concrete - with_inputs == set(SIMULABLE)
    assert {c.model for c in mo.FMU_COMPARISONS} == set(SIMULABLE)
    for name in sorted(concrete):
        exp = mo.experiment(name)
        assert exp is not None, f"{name} has no experiment annotation"
        assert exp.stop > exp.start == 0.0 and exp.interval and exp.tolerance <= 1e-9, name


@pytest.mark.parametrize("model", ["Mechanism", "MechanismMinimalForm", "ZeroDynamics"])
def test_experiments_are_the_fmus_default_experiments(model):
    fmu = COUNTERPARTS[model]
    default = read_model_description(str(built(fmu, 2))).defaultExperiment
    exp = mo.experiment(model)
    assert exp is not None
    assert (exp.start, exp.stop, exp.tolerance) == (
        float(default.startTime),
        float(default.stopTime),
        float(default.tolerance),
    )
    assert exp.interval == pytest.approx(float(default.stepSize), rel=1e-15)


# ---------------------------------------------------------------------------------------
# the library's layout and annotations


def package_dirs() -> list[Path]:
    return sorted(p.parent for p in mo.PACKAGE_DIR.rglob("package.mo"))


@pytest.mark.parametrize("folder", package_dirs(), ids=lambda p: p.name)
def test_package_order_lists_every_class_of_the_directory(folder):
    order = (folder / "package.order").read_text().split()
    files = {p.stem for p in folder.glob("*.mo") if p.name != "package.mo"}
    subpackages = {p.name for p in folder.iterdir() if (p / "package.mo").is_file()}
    assert len(order) == len(set(order))
    assert set(order) == files | subpackages
    within = mo.PACKAGE if folder == mo.PACKAGE_DIR else f"{mo.PACKAGE}.{folder.name}"
    for name in files:
        text = (folder / f"{name}.mo").read_text()
        assert text.startswith(f"within {within};\n"), name


def mo_files() -> list[Path]:
    return sorted(mo.PACKAGE_DIR.rglob("*.mo"))


@pytest.mark.parametrize("path", mo_files(), ids=lambda p: str(p.relative_to(mo.PACKAGE_DIR)))
def test_every_file_validates_and_is_in_rumocas_format(path):
    assert rumoca.validate(str(path)) == []
    source = path.read_text()
    assert rumoca.format(source, filename=path.name) == source


def test_every_class_is_documented_and_the_library_has_a_version():
    top = mo.annotation(mo.find_class(mo.PACKAGE).annotation)
    assert top["version"] == "0.1.0" and top["versionDate"]
    assert "Documentation" in top and top["Documentation"]["revisions"]
    undocumented = []
    for name, cls in mo.classes(("model", "block", "package", "function", "class")).items():
        ann = mo.annotation(cls.annotation)
        if not str(cls.comment).strip():
            undocumented.append(f"{name}: no description string")
        if cls.type != "function" and "info" not in ann.get("Documentation", {}):
            undocumented.append(f"{name}: no Documentation(info=...)")
    assert not undocumented, "\n".join(undocumented)


def test_loop_closure_functions_are_inlined_and_smooth():
    """Mechanism's loop closure is differentiated twice by the index reduction."""
    for name in ("e", "ePerp"):
        ann = mo.annotation(mo.find_class(f"Functions.{name}").annotation)
        assert ann["Inline"] is True and ann["smoothOrder"] >= 2, name


def test_units_si_mirrors_the_msl_declarations():
    """The types of Units.SI have the names, quantities, units, display units and minima of
    Modelica.Units.SI (MSL 4.0.0): a model reads the same with `import SI = Modelica.Units.SI`."""
    msl = {  # Modelica/Units.mo of the MSL 4.0.0
        "Angle": {"quantity": "Angle", "unit": "rad", "displayUnit": "deg"},
        "Length": {"quantity": "Length", "unit": "m"},
        "Position": "Length",
        "Time": {"quantity": "Time", "unit": "s"},
        "AngularVelocity": {"quantity": "AngularVelocity", "unit": "rad/s"},
        "AngularAcceleration": {"quantity": "AngularAcceleration", "unit": "rad/s2"},
        "Velocity": {"quantity": "Velocity", "unit": "m/s"},
        "Acceleration": {"quantity": "Acceleration", "unit": "m/s2"},
        "Period": {"quantity": "Time", "unit": "s"},
        "Mass": {"quantity": "Mass", "unit": "kg", "min": 0},
        "MomentOfInertia": {"quantity": "MomentOfInertia", "unit": "kg.m2"},
        "Force": {"quantity": "Force", "unit": "N"},
        "Torque": {"quantity": "Torque", "unit": "N.m"},
        "RotationalSpringConstant": {"quantity": "RotationalSpringConstant", "unit": "N.m/rad"},
        "Energy": {"quantity": "Energy", "unit": "J"},
    }
    declared = {n.split(".")[-1] for n in mo.classes(("type",)) if n.startswith("Units.SI.")}
    assert declared == set(msl)
    for name, expected in msl.items():
        (ext,) = mo.find_class(f"Units.SI.{name}").extends
        base = mi._dotted(ext.component)
        if isinstance(expected, str):
            assert base == expected and not mo.annotation(ext.class_modification), name
        else:
            assert base == "Real" and mo.annotation(ext.class_modification) == expected, name


# ---------------------------------------------------------------------------------------
# a second parser: pymoca flattens every model


@pytest.mark.parametrize("name", sorted(n for n in mo.classes() if not n.startswith("Icons.")))
def test_pymoca_flattens_every_model(name):
    from pymoca import ast, tree

    flat = tree.flatten(mo.library_tree(), ast.ComponentRef.from_string(mo.qualified(name)))
    cls = flat.classes[mo.qualified(name)]
    assert len(cls.symbols) > 0
    if not mo.find_class(name).partial:
        assert len(cls.equations) > 0


@pytest.mark.parametrize("model", sorted(COUNTERPARTS))
def test_pymoca_and_rumoca_read_the_same_interface(model):
    """Names, types, units, ranges and the literal defaults, as the two tools read them."""
    compiled = mo.load_model(model)
    interface = mi.public_interface(model)
    assert {n for n, c in interface.items() if c == "input"} == set(compiled.inputs.names)
    outputs = {n for n, c in interface.items() if c == "output"}
    assert (
        set(compiled.outputs.names)
        <= outputs
        <= set(compiled.outputs.names) | set(compiled.states.names)
    )
    public_params = {n for n, c in interface.items() if c == "parameter"}
    # rumoca calls the final (protected) parameters structural
    tunable = {n for n in compiled.parameters.names if compiled.parameters[n].kind != "structural"}
    assert public_params == tunable
    by_rumoca, by_pymoca = mi.rumoca_declarations(model), mi.pymoca_declarations(model)
    for name, p in by_pymoca.items():
        r = by_rumoca[name]
        assert (p.type, p.unit, p.min, p.max) == (r.type, r.unit, r.min, r.max), name
        if p.start is not None:
            assert p.start == r.start, name
