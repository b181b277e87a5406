"""Independent SciPy computation of the orbital stabilizer's design (paper Sec. 4).

Used only by the tests, as a cross-check of the OrbitalStabilizer FMU. It builds the
transverse linearization from `reference_model` (the independent Python mechanism), by
routes that differ from the C code where it can:

* the orbit and its period come from `solve_ivp` (DOP853) on alpha/beta/gamma of
  `reference_model.zd_abc`, in two legs (start -> right turning point -> start) with event
  location, instead of CVODE's root finding over the whole period;
* g_e = dF/de is a fourth-order central difference in e (the C code uses a complex step);
  g_ed = dF/ded is the exact central difference of the quadratic F in ed (any step);
  g_v = alpha g_x / g_y directly;
* A(t), B(t) are periodic cubic splines through 2048 orbit nodes, and the periodic Riccati
  equation is integrated backward with `solve_ivp` pass after pass until P(0) = P(T_q);
* the Floquet multipliers are the eigenvalues (numpy) of the closed-loop monodromy matrix.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import reference_model as rm
from numpy.typing import NDArray
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar

Array = NDArray[np.float64]

N_NODES = 2048
DE = 5e-6  # step of the central difference in e [m] (F varies fast in e: h^4 error ~1e-10)
DED = 0.1  # step of the (exact) central difference in ed [m/s]


def _xdd(design: rm.Design, x: float, xd: float, e: float, ed: float, ry: float) -> float:
    """xdd of the partially linearized plant at v = 0: f_x - g_x f_y / g_y."""
    mf = rm.minimal_form(design, (x, ry + e), (xd, ed))
    f, g = mf["f"], mf["g"]
    return float(f[0] - g[0] * f[1] / g[1])


def transverse_terms(design: rm.Design, x: float, xd: float, ry: float = rm.RY) -> dict[str, float]:
    """alpha, beta, gamma and the factorization terms g_e, g_ed, g_v at (x, xd) on y = ry."""
    alpha, beta, gamma = rm.zd_abc(design, x, ry)

    def big_f(e: float, ed: float) -> float:
        return alpha * _xdd(design, x, xd, e, ed, ry) + beta * xd**2 + gamma

    h = DE
    g_e = (-big_f(2 * h, 0) + 8 * big_f(h, 0) - 8 * big_f(-h, 0) + big_f(-2 * h, 0)) / (12 * h)
    g_ed = (big_f(0, DED) - big_f(0, -DED)) / (2 * DED)
    mf = rm.minimal_form(design, (x, ry), (xd, 0.0))
    g_v = alpha * mf["g"][0] / mf["g"][1]
    return {"alpha": alpha, "beta": beta, "gamma": gamma, "g_e": g_e, "g_ed": g_ed, "g_v": g_v}


@dataclass
class StabilizerDesign:
    T: float
    t_turn: float
    x_turn: float
    delta_1: float
    delta_2: float
    orbit: Any  # callable t -> (x, xd), periodic
    coeffs: dict[str, CubicSpline]
    P_sol: Any  # dense solution of the last backward pass, t -> P (6,)
    P0: Array
    residual: float
    passes: int
    P_min_eig: float
    multipliers: Array

    def P(self, t: float) -> Array:
        """P(t) as a 3x3 matrix, t taken modulo T."""
        p = self.P_sol(float(np.mod(t, self.T)))
        return _sym(p)

    def distance(self, x: float, xd: float) -> float:
        """The paper's normalized distance d((x, xd), Gamma_x), by brute force + refinement."""
        ts = np.linspace(0.0, self.T, 4001)
        pts = np.array([self.orbit(t) for t in ts])
        d2 = ((x - pts[:, 0]) / self.delta_1) ** 2 + ((xd - pts[:, 1]) / self.delta_2) ** 2
        k = int(np.argmin(d2))
        h = ts[1] - ts[0]

        def fun(t: float) -> float:
            xo, vo = self.orbit(t)
            return ((x - xo) / self.delta_1) ** 2 + ((xd - vo) / self.delta_2) ** 2

        res = minimize_scalar(
            fun, bounds=(ts[k] - h, ts[k] + h), method="bounded", options={"xatol": 1e-13}
        )
        return float(np.sqrt(min(res.fun, d2[k])))


def _sym(p: Array) -> Array:
    return np.array([[p[0], p[1], p[2]], [p[1], p[3], p[4]], [p[2], p[4], p[5]]])


def _orbit(
    design: rm.Design, xs: float, ry: float
) -> tuple[Any, float, float, float, float, float]:
    def rhs(t: float, z: Array) -> Array:
        a, b, g = rm.zd_abc(design, float(z[0]), ry)
        return np.array([z[1], -(b * z[1] ** 2 + g) / a])

    def xd_event(t: float, z: Array) -> float:
        return float(z[1])

    def xdd_event(t: float, z: Array) -> float:
        return float(rhs(t, z)[1])

    xd_event.terminal = True  # type: ignore[attr-defined]
    opts: dict[str, Any] = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-15, "dense_output": True}
    xd_event.direction = -1  # type: ignore[attr-defined]
    leg1 = solve_ivp(rhs, (0.0, 5.0), [xs, 0.0], events=[xd_event, xdd_event], **opts)
    t_turn = float(leg1.t_events[0][0])
    x_turn = float(leg1.y_events[0][0][0])
    xd_event.direction = 1  # type: ignore[attr-defined]
    leg2 = solve_ivp(
        rhs, (t_turn, t_turn + 5.0), [x_turn, 0.0], events=[xd_event, xdd_event], **opts
    )
    T = float(leg2.t_events[0][0])
    v_ext = [float(y[1]) for y in leg1.y_events[1]] + [float(y[1]) for y in leg2.y_events[1]]
    delta_1 = x_turn - xs
    delta_2 = max(v_ext) - min(v_ext)

    def orbit(t: float) -> Array:
        tw = float(np.mod(t, T))
        return leg1.sol(tw) if tw <= t_turn else leg2.sol(tw)

    return orbit, T, t_turn, x_turn, delta_1, delta_2


def _coefficients(
    design: rm.Design, orbit: Callable[[float], Array], T: float, ry: float
) -> tuple[Array, dict[str, CubicSpline]]:
    """A(t) and B(t)'s varying entries along the orbit at N_NODES nodes, as periodic
    splines; and the nodes."""
    ts = np.linspace(0.0, T, N_NODES + 1)
    rows = []
    for t in ts[:-1]:
        x, xd = orbit(t)
        tr = transverse_terms(design, float(x), float(xd), ry)
        k = 2.0 * xd / tr["alpha"]
        rows.append([-k * tr["beta"], k * tr["g_e"], k * tr["g_ed"], k * tr["g_v"]])
    table = np.array(rows + [rows[0]])
    coeffs = {
        name: CubicSpline(ts, table[:, i], bc_type="periodic")
        for i, name in enumerate(["a11", "a12", "a13", "b1"])
    }
    return ts, coeffs


def _linearization(
    coeffs: dict[str, CubicSpline], T: float
) -> Callable[[float], tuple[Array, Array]]:
    """t -> (A(t), B(t)) of the transverse linearization, T-periodic."""

    def ab(t: float) -> tuple[Array, Array]:
        tw = float(np.mod(t, T))
        a = np.array(
            [
                [coeffs["a11"](tw), coeffs["a12"](tw), coeffs["a13"](tw)],
                [0.0, 0.0, 1.0],
                [0.0, 0.0, 0.0],
            ]
        )
        b = np.array([coeffs["b1"](tw), 0.0, 1.0])
        return a, b

    return ab


def _periodic_riccati(
    ab: Callable[[float], tuple[Array, Array]], q: Array, rc: float, T: float, tol: float,
    max_passes: int,
) -> tuple[Any, Array, float, int]:  # fmt: skip
    """Backward passes over [0, T] from P(T) = 0, each starting from the last P(0), until
    P(0) changes by at most tol (relative): the last pass's solution, P(0) packed, the
    residual and the passes made."""
    iu = np.triu_indices(3)

    def riccati(t: float, p6: Array) -> Array:
        a, b = ab(t)
        p = _sym(p6)
        pb = p @ b
        dp = -(a.T @ p + p @ a + q - np.outer(pb, pb) / rc)
        return dp[iu]

    p_end = np.zeros(6)
    residual = np.inf
    sol = None
    passes = 0
    for passes in range(1, max_passes + 1):  # noqa: B007
        sol = solve_ivp(
            riccati, (T, 0.0), p_end, method="DOP853", rtol=1e-12, atol=1e-10, dense_output=True
        )
        p0 = sol.y[:, -1]
        residual = float(np.max(np.abs(p0 - p_end)) / np.max(np.abs(p0)))
        p_end = p0
        if residual <= tol:
            break
    assert sol is not None
    return sol, p_end, residual, passes


def design_stabilizer(
    design: rm.Design,
    xs: float = rm.XC + rm.AMP,
    ry: float = rm.RY,
    qc: tuple[float, float, float] = (100.0, 500.0, 100.0),
    rc: float = 1.0,
    tol: float = 1e-10,
    max_passes: int = 30,
) -> StabilizerDesign:
    orbit, T, t_turn, x_turn, delta_1, delta_2 = _orbit(design, xs, ry)
    ts, coeffs = _coefficients(design, orbit, T, ry)
    q = np.diag(qc)
    ab = _linearization(coeffs, T)
    sol, p_end, residual, passes = _periodic_riccati(ab, q, rc, T, tol, max_passes)
    p_sol = sol.sol
    p_min = min(float(np.linalg.eigvalsh(_sym(p_sol(t)))[0]) for t in ts)

    def closed_loop(t: float, phi: Array) -> Array:
        a, b = ab(t)
        p = _sym(p_sol(float(np.mod(t, T))))
        acl = a - np.outer(b, b @ p) / rc
        return (acl @ phi.reshape(3, 3)).ravel()

    mono = solve_ivp(
        closed_loop, (0.0, T), np.eye(3).ravel(), method="DOP853", rtol=1e-12, atol=1e-14
    )
    multipliers = np.linalg.eigvals(mono.y[:, -1].reshape(3, 3))
    return StabilizerDesign(
        T=T,
        t_turn=t_turn,
        x_turn=x_turn,
        delta_1=delta_1,
        delta_2=delta_2,
        orbit=orbit,
        coeffs=coeffs,
        P_sol=p_sol,
        P0=_sym(p_end),
        residual=residual,
        passes=passes,
        P_min_eig=p_min,
        multipliers=multipliers,
    )
