"""Independent Python/SciPy reference model of the underactuated five-bar mechanism.

Used only by the test suite, as an independent check of the C models inside the FMUs.
It follows the case study of docs/case_study.md (geometry, inverse kinematics, inertia,
springs, dynamics, zero dynamics, cost), but derives the quantities by different routes
where it can:

* the joint mass matrix and the Coriolis matrix come from the link kinematics
  (COM velocity Jacobians and angular velocities), not from the ``c_jk`` formula;
* the end-effector Jacobian ``J = dq/dchi`` and the velocity-product term ``omega_q``
  come from the stacked Jacobian ``[h_q; phi_q]`` of the end-effector map and of the
  loop constraint, not from the dyad matrices ``K1`` and ``K2``;
* ``gamma'`` (for ``Omega``) is the analytic derivative of the same stacked system.

All numbers are copied from docs/case_study.md: nothing here reads files at run time.
Units: SI. Angles in rad, counter-clockwise positive.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import quad, solve_ivp

Array = NDArray[np.float64]

# ---------------------------------------------------------------------------------------
# Constants (docs/case_study.md sec. 1-3 and 6)
# ---------------------------------------------------------------------------------------

#: ground pivot of the actuated joint q1
A_PIVOT: Array = np.array([-0.19, 0.15])
#: second ground pivot (frame origin), where link 4 is hinged
B_PIVOT: Array = np.array([0.0, 0.0])

L1 = 0.080
L2 = 0.235
L3 = 0.052
L4 = 0.135
LENGTHS: Array = np.array([L1, L2, L3, L4])

#: link masses [kg] at the nominal depth delta = 0.02 (links 3 and 4 scale with delta)
MASSES_NOMINAL: Array = np.array([0.071, 0.195, 0.049, 0.115])
#: link moments of inertia about the COM [kg m^2] at the nominal depth
INERTIAS_NOMINAL: Array = np.array([0.188e-3, 1.041e-3, 0.035e-3, 0.767e-3])
DELTA_NOMINAL = 0.02
#: depth at which the mass penalty of J2 vanishes
DELTA_PENALTY_REF = 0.01

#: spring rest angles: absolute angle th4 of link 4 (kb) and relative angle q4 (kt)
TH4_REST = -1.7122506063179996
Q4_REST = -0.7929773792348672

#: stroke centre, virtual-constraint height, amplitude and period of the reference
XC = -0.0125
RY = 0.175
AMP = -0.011
TR = 0.4579

#: minimal-form domain: |sin q2| and |sin q4| must stay above this
SIN_MIN = 0.02

#: th = S q
S_MAT: Array = np.tril(np.ones((4, 4)))
#: input map (torque on q1)
B_INPUT: Array = np.array([1.0, 0.0, 0.0, 0.0])

# a[i, j]: lever of joint j in the COM position of link i (COM at the midpoint)
_LEVER: Array = np.array(
    [
        [LENGTHS[j] if j < i else (LENGTHS[i] / 2.0 if j == i else 0.0) for j in range(4)]
        for i in range(4)
    ]
)
_E_CHI: Array = np.vstack([np.eye(2), np.zeros((2, 2))])


class InfeasibleDesign(RuntimeError):
    """The zero-dynamics orbit of a design leaves the minimal-form domain N."""


class IKError(ValueError):
    """The inverse kinematics has no solution at the requested end-effector position."""


@dataclass(frozen=True)
class Design:
    """Design vector p: spring stiffnesses [N m/rad] and depths of links 4 (b) and 3 (t)."""

    k_b: float
    k_t: float
    delta_b: float = 0.02
    delta_t: float = 0.02


@dataclass(frozen=True)
class CostWeights:
    """Cost weights, each a multiple of the 2x2 identity (docs/case_study.md sec. 6.2)."""

    q: float = 100.0
    r: float = 10.0
    s: float = 10.0
    l: float = 200.0  # noqa: E741


DEFAULT_WEIGHTS = CostWeights()


# ---------------------------------------------------------------------------------------
# Small helpers
# ---------------------------------------------------------------------------------------


def wrap(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    return float(a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi)))


def _e(t: float) -> Array:
    return np.array([math.cos(t), math.sin(t)])


def _dirs(th: Array) -> tuple[Array, Array]:
    """Columns e(th_i) and e_perp(th_i), both 2x4."""
    c, s = np.cos(th), np.sin(th)
    return np.vstack([c, s]), np.vstack([-s, c])


def link_masses(design: Design) -> Array:
    """Masses of links 1..4 [kg]."""
    m = MASSES_NOMINAL.copy()
    m[2] *= design.delta_t / DELTA_NOMINAL
    m[3] *= design.delta_b / DELTA_NOMINAL
    return m


def link_inertias(design: Design) -> Array:
    """COM moments of inertia of links 1..4 [kg m^2]."""
    j = INERTIAS_NOMINAL.copy()
    j[2] *= design.delta_t / DELTA_NOMINAL
    j[3] *= design.delta_b / DELTA_NOMINAL
    return j


def mass(design: Design) -> float:
    """Total moving mass m1 + m2 + m3 + m4 [kg]."""
    return float(np.sum(link_masses(design)))


def m3(design: Design) -> float:
    """Mass of link 3 (the "top" link, depth delta_t) [kg]."""
    return float(link_masses(design)[2])


def m4(design: Design) -> float:
    """Mass of link 4 (the "bottom" link, depth delta_b) [kg]."""
    return float(link_masses(design)[3])


def mass_penalty(design: Design, weights: CostWeights = DEFAULT_WEIGHTS) -> float:
    """delta^T L delta with delta = (delta_b - 0.01, delta_t - 0.01)."""
    d = np.array([design.delta_b - DELTA_PENALTY_REF, design.delta_t - DELTA_PENALTY_REF])
    return float(weights.l * d @ d)


def reference(t: float) -> tuple[float, float]:
    """Reference r_x(t) and its derivative."""
    w = 2.0 * math.pi / TR
    return XC + AMP * math.cos(w * t), -AMP * w * math.sin(w * t)


# ---------------------------------------------------------------------------------------
# Kinematics
# ---------------------------------------------------------------------------------------


def ik(chi: ArrayLike) -> tuple[Array, Array, Array, Array]:
    """Inverse kinematics (the + branches of both dyads).

    Returns q (relative angles, q2..q4 wrapped to (-pi, pi]), theta = S q (absolute link
    angles), and the joint positions C and E. Raises IKError when a dyad cannot close.
    """
    d_pt = np.asarray(chi, dtype=float).reshape(2)
    # dyad 1: A - C - D
    d1 = d_pt - A_PIVOT
    rho1 = math.hypot(d1[0], d1[1])
    cb1 = (L1**2 + rho1**2 - L2**2) / (2.0 * L1 * rho1)
    # dyad 2: B - E - D
    d2 = B_PIVOT - d_pt
    rho2 = math.hypot(d2[0], d2[1])
    cb2 = (L3**2 + rho2**2 - L4**2) / (2.0 * L3 * rho2)
    if not (abs(cb1) <= 1.0 and abs(cb2) <= 1.0):
        raise IKError(f"IK has no solution at chi = {d_pt.tolist()} (cos b = {cb1}, {cb2})")
    th1 = math.atan2(d1[1], d1[0]) + math.acos(cb1)
    c_pt = A_PIVOT + L1 * _e(th1)
    th2 = math.atan2(d_pt[1] - c_pt[1], d_pt[0] - c_pt[0])
    th3 = math.atan2(d2[1], d2[0]) + math.acos(cb2)
    e_pt = d_pt + L3 * _e(th3)
    th4 = math.atan2(B_PIVOT[1] - e_pt[1], B_PIVOT[0] - e_pt[0])
    q = np.array([th1, wrap(th2 - th1), wrap(th3 - th2), wrap(th4 - th3)])
    return q, S_MAT @ q, c_pt, e_pt


def end_effector(q: ArrayLike) -> Array:
    """Forward kinematics of joint D: chi = h(q) = A + l1 e(th1) + l2 e(th2)."""
    th = S_MAT @ np.asarray(q, dtype=float)
    return A_PIVOT + L1 * _e(th[0]) + L2 * _e(th[1])


def constraint(q: ArrayLike) -> Array:
    """Loop-closure constraint phi(q) = A + sum_i l_i e(th_i) - B (2,)."""
    th = S_MAT @ np.asarray(q, dtype=float)
    e, _ = _dirs(th)
    return A_PIVOT + e @ LENGTHS - B_PIVOT


def constraint_jacobian(q: ArrayLike) -> Array:
    """phi_q = [l1 e_perp(th1), ..., l4 e_perp(th4)] S (2x4)."""
    th = S_MAT @ np.asarray(q, dtype=float)
    _, ep = _dirs(th)
    return (ep * LENGTHS) @ S_MAT


def _stacked_jacobian(th: Array) -> Array:
    """[h_q; phi_q] (4x4): rows 0-1 end effector D, rows 2-3 loop constraint."""
    _, ep = _dirs(th)
    k = np.zeros((4, 4))
    k[0:2, 0:2] = ep[:, 0:2] * LENGTHS[0:2]
    k[2:4, :] = ep * LENGTHS
    return k @ S_MAT


def _stacked_jacobian_rate(th: Array, thd: Array) -> Array:
    """d/dt [h_q; phi_q] along th_d (4x4), from d/dt e_perp(t) = -e(t) t_d."""
    e, _ = _dirs(th)
    k = np.zeros((4, 4))
    k[0:2, 0:2] = -e[:, 0:2] * LENGTHS[0:2] * thd[0:2]
    k[2:4, :] = -e * LENGTHS * thd
    return k @ S_MAT


# ---------------------------------------------------------------------------------------
# Dynamics in joint coordinates (paper eq. 1)
# ---------------------------------------------------------------------------------------


def _com_jacobians(q: Array, qd: Array | None) -> tuple[list[Array], list[Array]]:
    """COM velocity Jacobians d p_i/dq (2x4) and their time derivatives (if qd given)."""
    th = S_MAT @ q
    e, ep = _dirs(th)
    jv: list[Array] = []
    jvd: list[Array] = []
    thd = S_MAT @ qd if qd is not None else None
    for i in range(4):
        # p_i = A + sum_j a_ij e(th_j)  ->  dp_i/dth_j = a_ij e_perp(th_j)
        jv.append((ep * _LEVER[i]) @ S_MAT)
        if thd is not None:
            jvd.append((-e * _LEVER[i] * thd) @ S_MAT)
    return jv, jvd


def com_positions(q: ArrayLike) -> Array:
    """COM positions of links 1..4 (4x2)."""
    th = S_MAT @ np.asarray(q, dtype=float)
    e, _ = _dirs(th)
    return np.array([A_PIVOT + e @ _LEVER[i] for i in range(4)])


def joint_mass_matrix(design: Design, q: ArrayLike) -> Array:
    """M(q) = sum_i m_i Jv_i^T Jv_i + J_i w_i^T w_i, with w_i = d th_i / dq (4x4)."""
    qa = np.asarray(q, dtype=float)
    m, jc = link_masses(design), link_inertias(design)
    jv, _ = _com_jacobians(qa, None)
    mm = np.zeros((4, 4))
    for i in range(4):
        mm += m[i] * jv[i].T @ jv[i] + jc[i] * np.outer(S_MAT[i], S_MAT[i])
    return mm


def coriolis(design: Design, q: ArrayLike, qd: ArrayLike) -> Array:
    """C(q, qd) = sum_i m_i Jv_i^T dJv_i/dt (Newton-Euler form; M_dot - 2C is skew)."""
    qa, qda = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    m = link_masses(design)
    jv, jvd = _com_jacobians(qa, qda)
    cc = np.zeros((4, 4))
    for i in range(4):
        cc += m[i] * jv[i].T @ jvd[i]
    return cc


def spring_deflections(q: ArrayLike) -> tuple[float, float]:
    """Wrapped spring deflections (th4 - th4_0, q4 - q4_0)."""
    qa = np.asarray(q, dtype=float)
    return wrap(float(np.sum(qa)) - TH4_REST), wrap(float(qa[3]) - Q4_REST)


def spring_potential(design: Design, q: ArrayLike) -> float:
    """V = 1/2 kb (th4 - th4_0)^2 + 1/2 kt (q4 - q4_0)^2."""
    db, dt = spring_deflections(q)
    return 0.5 * design.k_b * db**2 + 0.5 * design.k_t * dt**2


def spring_gradient(design: Design, q: ArrayLike) -> Array:
    """G(q) = dV/dq (4,)."""
    db, dt = spring_deflections(q)
    g = design.k_b * db * np.ones(4)
    g[3] += design.k_t * dt
    return g


def spring_hessian(design: Design) -> Array:
    """Constant Hessian d^2 V / dq^2 (4x4)."""
    h = design.k_b * np.ones((4, 4))
    h[3, 3] += design.k_t
    return h


def energy(design: Design, q: ArrayLike, qd: ArrayLike) -> float:
    """Kinetic energy (from the COM velocities and link angular rates) plus spring energy."""
    qa, qda = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
    m, jc = link_masses(design), link_inertias(design)
    jv, _ = _com_jacobians(qa, None)
    w = S_MAT @ qda
    kin = 0.0
    for i in range(4):
        v = jv[i] @ qda
        kin += 0.5 * m[i] * float(v @ v) + 0.5 * jc[i] * w[i] ** 2
    return kin + spring_potential(design, qa)


# ---------------------------------------------------------------------------------------
# Minimal form (paper eq. 5)
# ---------------------------------------------------------------------------------------


def minimal_form(design: Design, chi: ArrayLike, chid: ArrayLike) -> dict[str, Any]:
    """Minimal-form terms at q = q(chi), qd = J chid.

    Keys: q, theta, qd, J (4x2), omega_q (4,), M_chi (2x2), n_chi (2,), G_chi (2,),
    B_chi (2,), f (2,), g (2,), tau0 = -f_y/g_y, tau_v = 1/g_y, sin_q2, sin_q4.
    """
    chid_a = np.asarray(chid, dtype=float).reshape(2)
    q, th, _, _ = ik(chi)
    k = _stacked_jacobian(th)
    jac = np.linalg.solve(k, _E_CHI)
    qd = jac @ chid_a
    thd = S_MAT @ qd
    # [h_q; phi_q] qdd + d/dt[h_q; phi_q] qd = [chi_dd; 0]
    omega_q = -np.linalg.solve(k, _stacked_jacobian_rate(th, thd) @ qd)
    mm = joint_mass_matrix(design, q)
    cc = coriolis(design, q, qd)
    gg = spring_gradient(design, q)
    m_chi = jac.T @ mm @ jac
    n_chi = jac.T @ (mm @ omega_q + cc @ qd)
    g_chi = jac.T @ gg
    b_chi = jac.T @ B_INPUT
    f = -np.linalg.solve(m_chi, n_chi + g_chi)
    g = np.linalg.solve(m_chi, b_chi)
    return {
        "q": q,
        "theta": th,
        "qd": qd,
        "J": jac,
        "omega_q": omega_q,
        "M_chi": m_chi,
        "n_chi": n_chi,
        "G_chi": g_chi,
        "B_chi": b_chi,
        "f": f,
        "g": g,
        "tau0": float(-f[1] / g[1]),
        "tau_v": float(1.0 / g[1]),
        "sin_q2": math.sin(q[1]),
        "sin_q4": math.sin(q[3]),
    }


def simulate_minimal(
    design: Design,
    chi0: ArrayLike,
    chid0: ArrayLike,
    u: Callable[[float], float],
    t_eval: ArrayLike,
    rtol: float = 1e-11,
    atol: float = 1e-13,
) -> dict[str, Array]:
    """Integrate the minimal-form ODE chi_dd = f + g u with DOP853."""
    te = np.asarray(t_eval, dtype=float)

    def rhs(t: float, z: Array) -> Array:
        mf = minimal_form(design, z[0:2], z[2:4])
        return np.concatenate([z[2:4], mf["f"] + mf["g"] * u(t)])

    z0 = np.concatenate([np.asarray(chi0, dtype=float), np.asarray(chid0, dtype=float)])
    sol = solve_ivp(rhs, (te[0], te[-1]), z0, method="DOP853", t_eval=te, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"minimal-form integration failed: {sol.message}")
    return {"t": sol.t, "chi": sol.y[0:2].T, "chid": sol.y[2:4].T}


def simulate_constrained(
    design: Design,
    chi0: ArrayLike,
    chid0: ArrayLike,
    u: Callable[[float], float],
    t_eval: ArrayLike,
    rtol: float = 1e-11,
    atol: float = 1e-13,
    baumgarte: float = 20.0,
) -> dict[str, Array]:
    """Integrate the index-1 DAE of paper eq. (1) in the four joint angles.

    M qdd + C qd + G = b u + phi_q^T lambda, with the multipliers solved at every RHS
    evaluation from [[M, -phi_q^T], [phi_q, 0]] [qdd; lambda] = [b u - C qd - G; rhs_c],
    rhs_c = -d/dt(phi_q) qd - 2 w phi_d - w^2 phi (Baumgarte stabilisation, w = baumgarte).
    Returns t, q (n x 4), qd (n x 4), lam (n x 2), phi (n x 2).
    """
    te = np.asarray(t_eval, dtype=float)
    mf = minimal_form(design, chi0, chid0)
    w = baumgarte

    def accel(t: float, q: Array, qd: Array) -> tuple[Array, Array]:
        th, thd = S_MAT @ q, S_MAT @ qd
        e, _ = _dirs(th)
        mm = joint_mass_matrix(design, q)
        cc = coriolis(design, q, qd)
        gg = spring_gradient(design, q)
        phi = A_PIVOT + e @ LENGTHS - B_PIVOT
        pq = constraint_jacobian(q)
        conv = -(e * LENGTHS * thd**2).sum(axis=1)  # d/dt(phi_q) qd
        aug = np.zeros((6, 6))
        aug[0:4, 0:4] = mm
        aug[0:4, 4:6] = -pq.T
        aug[4:6, 0:4] = pq
        rhs_v = np.concatenate(
            [B_INPUT * u(t) - cc @ qd - gg, -conv - 2.0 * w * (pq @ qd) - w**2 * phi]
        )
        sol = np.linalg.solve(aug, rhs_v)
        return sol[0:4], sol[4:6]

    def rhs(t: float, z: Array) -> Array:
        qdd, _ = accel(t, z[0:4], z[4:8])
        return np.concatenate([z[4:8], qdd])

    z0 = np.concatenate([mf["q"], mf["qd"]])
    sol = solve_ivp(rhs, (te[0], te[-1]), z0, method="DOP853", t_eval=te, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"DAE integration failed: {sol.message}")
    q_t, qd_t = sol.y[0:4].T, sol.y[4:8].T
    lam = np.array([accel(t, a, b)[1] for t, a, b in zip(sol.t, q_t, qd_t, strict=True)])
    phi = np.array([constraint(a) for a in q_t])
    return {"t": sol.t, "q": q_t, "qd": qd_t, "lam": lam, "phi": phi}


# ---------------------------------------------------------------------------------------
# Zero dynamics of the VHC y = ry (docs/case_study.md sec. 5)
# ---------------------------------------------------------------------------------------


def _bperp(b_chi: Array) -> Array:
    return np.array([b_chi[1], -b_chi[0]])


def zd_abc(design: Design, x: float, ry: float = RY) -> tuple[float, float, float]:
    """alpha, beta, gamma of alpha xdd + beta xd^2 + gamma = 0, Bperp = (B_chi2, -B_chi1)."""
    mf = minimal_form(design, (x, ry), (1.0, 0.0))
    bp = _bperp(mf["B_chi"])
    return (
        float(bp @ mf["M_chi"][:, 0]),
        float(bp @ mf["n_chi"]),
        float(bp @ mf["G_chi"]),
    )


def _zd_tau0_from(mf: dict[str, Any], xd: float) -> float:
    mc, gc, bc = mf["M_chi"], mf["G_chi"], mf["B_chi"]
    n = xd**2 * mf["n_chi"]
    alpha = bc[1] * mc[0, 0] - bc[0] * mc[1, 0]
    return float((mc[0, 0] * (n[1] + gc[1]) - mc[1, 0] * (n[0] + gc[0])) / alpha)


def zd_tau0(design: Design, x: float, xd: float, ry: float = RY) -> float:
    """Torque that keeps y = ry (yd = ydd = 0) at (x, xd)."""
    return _zd_tau0_from(minimal_form(design, (x, ry), (1.0, 0.0)), xd)


def zd_gamma_prime(design: Design, x: float, ry: float = RY) -> float:
    """d gamma / dx, analytic, through the derivative of the stacked system K J = E.

    dJ/dx = -K^-1 (dK/dx) J with dK/dx = d/dt K along qd = J e1; then
    dB_chi/dx = dJ^T b and dG_chi/dx = dJ^T G + J^T H J e1.
    """
    q, th, _, _ = ik((x, ry))
    k = _stacked_jacobian(th)
    jac = np.linalg.solve(k, _E_CHI)
    qd = jac[:, 0]
    djac = -np.linalg.solve(k, _stacked_jacobian_rate(th, S_MAT @ qd) @ jac)
    gg = spring_gradient(design, q)
    b_chi = jac.T @ B_INPUT
    db_chi = djac.T @ B_INPUT
    g_chi = jac.T @ gg
    dg_chi = djac.T @ gg + jac.T @ spring_hessian(design) @ qd
    return float(_bperp(db_chi) @ g_chi + _bperp(b_chi) @ dg_chi)


def omega(design: Design, x0: float = XC, ry: float = RY) -> float:
    """Omega(p) = d/dx (gamma/alpha) at the equilibrium x0 (= x_c, where gamma = 0)."""
    # d/dx (gamma/alpha) = gamma'/alpha - gamma alpha'/alpha^2, and gamma(x0) = 0
    alpha = zd_abc(design, x0, ry)[0]
    return zd_gamma_prime(design, x0, ry) / alpha


def shiriaev_integral(
    design: Design, x: float, xd: float, xs: float, xds: float, ry: float = RY
) -> float:
    """Shiriaev's integral of motion of the zero dynamics (paper Sec. 4).

    I = xd^2 - Psi(xs, x) [xds^2 - 2 int_xs^x Psi(z, xs) gamma/alpha dz],
    Psi(a, b) = exp(-2 int_a^b beta/alpha dz).
    """
    opts = {"epsabs": 1e-15, "epsrel": 1e-13, "limit": 200}

    def ratios(z: float) -> tuple[float, float]:
        a, b, g = zd_abc(design, z, ry)
        return b / a, g / a

    def log_psi(a: float, b: float) -> float:
        return -2.0 * quad(lambda z: ratios(z)[0], a, b, **opts)[0]

    inner = quad(lambda z: math.exp(log_psi(z, xs)) * ratios(z)[1], xs, x, **opts)[0]
    return float(xd**2 - math.exp(log_psi(xs, x)) * (xds**2 - 2.0 * inner))


def _zd_terms(design: Design, ry: float) -> Callable[[float], dict[str, Any]]:
    """The minimal form with alpha, beta, gamma at (x, ry), the last point memoized (the
    solver and its events ask for the same x in turn)."""
    cache: dict[float, dict[str, Any]] = {}

    def terms(x: float) -> dict[str, Any]:
        hit = cache.get(x)
        if hit is not None:
            return hit
        try:
            mf = minimal_form(design, (x, ry), (1.0, 0.0))
        except IKError as exc:
            raise InfeasibleDesign(f"{design}: IK fails at x = {x}: {exc}") from exc
        bp = _bperp(mf["B_chi"])
        mf["alpha"] = float(bp @ mf["M_chi"][:, 0])
        mf["beta"] = float(bp @ mf["n_chi"])
        mf["gamma"] = float(bp @ mf["G_chi"])
        cache.clear()
        cache[x] = mf
        return mf

    return terms


def _zd_domain_events(
    terms: Callable[[float], dict[str, Any]], sign0: float
) -> tuple[list[Callable[[float, Array], float]], list[str]]:
    """The terminal events at the border of the minimal-form domain, and their names."""

    def ev_sin_q2(t: float, z: Array) -> float:
        return abs(terms(float(z[0]))["sin_q2"]) - SIN_MIN

    def ev_sin_q4(t: float, z: Array) -> float:
        return abs(terms(float(z[0]))["sin_q4"]) - SIN_MIN

    def ev_alpha(t: float, z: Array) -> float:
        return sign0 * terms(float(z[0]))["alpha"]

    events = [ev_sin_q2, ev_sin_q4, ev_alpha]
    names = ["|sin q2| < 0.02", "|sin q4| < 0.02", "alpha changes sign"]
    for ev in events:
        ev.terminal = True  # type: ignore[attr-defined]
    return events, names


def simulate_zero_dynamics(
    design: Design,
    t_end: float = TR,
    t_eval: ArrayLike | None = None,
    weights: CostWeights = DEFAULT_WEIGHTS,
    ry: float = RY,
    rtol: float = 1e-10,
    atol: float = 1e-13,
) -> dict[str, Any]:
    """Integrate the zero dynamics from (x_c + A, 0) with the running costs (DOP853).

    State (x, xd, int eps^T Q eps, int tau^2). Raises InfeasibleDesign when the orbit
    leaves the minimal-form domain N (IK failure, |sin q2| or |sin q4| < 0.02, alpha
    changing sign). Returns t, xbar, xbar_d, tau, r_x, r_x_d (at t_eval, or at the solver
    steps), accuracy, energy, J1, J2, mass_penalty, x_end, xd_end and the dense solution.
    """
    terms = _zd_terms(design, ry)
    x_start = XC + AMP
    alpha0 = terms(x_start)["alpha"]
    if alpha0 == 0.0 or min(abs(terms(x_start)["sin_q2"]), abs(terms(x_start)["sin_q4"])) < SIN_MIN:
        raise InfeasibleDesign(f"{design}: start point x = {x_start} is outside the domain")
    sign0 = math.copysign(1.0, alpha0)

    def rhs(t: float, z: Array) -> Array:
        mf = terms(float(z[0]))
        xd = z[1]
        xdd = -(mf["beta"] * xd**2 + mf["gamma"]) / mf["alpha"]
        tau = _zd_tau0_from(mf, xd)
        rx, rxd = reference(t)
        ex, ev = z[0] - rx, xd - rxd
        return np.array([xd, xdd, weights.q * (ex * ex + ev * ev), tau * tau])

    events, names = _zd_domain_events(terms, sign0)
    sol = solve_ivp(
        rhs,
        (0.0, t_end),
        np.array([x_start, 0.0, 0.0, 0.0]),
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=events,
        dense_output=True,
    )
    if sol.status == 1:
        which = [n for n, te in zip(names, sol.t_events, strict=True) if len(te)]
        raise InfeasibleDesign(f"{design}: orbit leaves the domain at t = {sol.t[-1]}: {which}")
    if not sol.success:
        raise InfeasibleDesign(f"{design}: zero-dynamics integration failed: {sol.message}")
    return _zd_results(design, sol, t_end, t_eval, weights, ry)


def _zd_results(
    design: Design, sol: Any, t_end: float, t_eval: ArrayLike | None, weights: CostWeights,
    ry: float,
) -> dict[str, Any]:  # fmt: skip
    """The costs at t_end and the orbit (at t_eval, or at the solver's steps)."""
    x_end, xd_end, acc_run, en_run = (float(v) for v in sol.y[:, -1])
    rx_end, rxd_end = reference(t_end)
    accuracy = acc_run + weights.s * ((x_end - rx_end) ** 2 + (xd_end - rxd_end) ** 2)
    j1 = accuracy + weights.r * en_run
    pen = mass_penalty(design, weights)

    if t_eval is None:
        t_out = sol.t
        z_out = sol.y
    else:
        t_out = np.asarray(t_eval, dtype=float)
        z_out = sol.sol(t_out)
    xbar, xbar_d = z_out[0], z_out[1]
    tau = np.array(
        [zd_tau0(design, float(a), float(b), ry) for a, b in zip(xbar, xbar_d, strict=True)]
    )
    ref = np.array([reference(float(t)) for t in t_out]).reshape(-1, 2)
    return {
        "t": t_out,
        "xbar": xbar,
        "xbar_d": xbar_d,
        "tau": tau,
        "r_x": ref[:, 0],
        "r_x_d": ref[:, 1],
        "accuracy": accuracy,
        "energy": en_run,
        "J1": j1,
        "J2": j1 + pen,
        "mass_penalty": pen,
        "x_end": x_end,
        "xd_end": xd_end,
        "sol": sol.sol,
    }
