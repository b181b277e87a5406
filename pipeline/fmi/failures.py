"""Why an FMU refused a design, in words: the FMUs report every error under a log category
(declared in their model descriptions' <LogCategories>); this one table turns a category into
what a study's summary says. A study never reads meaning out of a message's text."""

from __future__ import annotations

#: log category -> what it means for a design (the core's categories and the models' own)
WORDS: dict[str, str] = {
    "badParameter": "a parameter value is refused (outside its range, or it makes the model "
    "undefined)",
    "badInput": "an input value is refused",
    "badArgument": "an FMI call got an invalid argument",
    "badCallSequence": "an FMI call out of sequence",
    "badValueReference": "an unknown value reference",
    "domainLeft": "the trajectory leaves the domain of the minimal form",
    "nonFinite": "a computed value is not finite",
    "solverFailure": "the integrator failed",
    "workLimit": "the integrator's work limit was reached",
    "unsupported": "an unsupported FMI function",
    "outOfMemory": "out of memory",
    "logStatusError": "an error of no more specific class",
    # ZeroDynamics
    "illConditioned": "ill-conditioned: alpha comes so near zero on the orbit that the costs are "
    "not resolved (estimated_error above accept_error)",
    "deadPoint": "a dyad comes near its dead point on the orbit (dyad_margin below "
    "dyad_margin_min)",
    # OrbitalStabilizer
    "noOrbit": "no closed zero-dynamics orbit to stabilize",
    "riccatiFailure": "no periodic solution of the Riccati equation",
    "controllerRange": "the measured state is outside the controller's range",
}


def words(category: str) -> str:
    """What a category means; an unknown one (another FMU's) is shown as it is."""
    return WORDS.get(category, category or "the FMU refused the design (no category)")
