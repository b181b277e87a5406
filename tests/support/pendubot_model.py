"""Independent Python/SciPy model of the spring pendubot (configs/mechanisms/pendubot.toml,
issue 22), used only by the tests as a check of the generated FMUs.

It does NOT use the minimal form in chi = (x, y). It works in the joint angles
q = (q1, q2), q1 the absolute angle of link 1 (actuated), q2 = th2 - q1 the elbow:

    M(q) qdd + C(q, qd) qd + K (q - q_rest) = (u, 0),

M and C from the centre-of-mass velocity Jacobians of the two links and the tip mass. The
virtual constraint y = r_y is imposed by its second derivative, ydd = J_y qdd + Jdot_y qd = 0,
solved together with the dynamics for (qdd, u): three linear equations. That gives
xdd(x, xd) and tau_0(x, xd) on y = r_y; the zero-dynamics centre x0 (where xdd(x, 0) = 0)
and Omega = d/dx (gamma/alpha) at x0 = -d/dx xdd(x, 0), since alpha xdd + beta xd^2 + gamma
= 0 gives gamma/alpha = -xdd(x, 0). The derivative is a complex step in q (exact to
rounding), mapped to x by dq/dx = J^-1 e_x.

The costs are those of the ZeroDynamics FMU (tests/support/reference_model.py,
docs/case_study.md sec. 6): accuracy = int Q_x e^2 + Q_v edot^2 + S_x e(T)^2 + S_v edot(T)^2,
energy = int tau_0^2, J1 = accuracy + R energy, from the turning point (x_c + A, 0) against
r_x = x_c + A cos(2 pi t / T_r), integrated with DOP853.

Physics pinned by the issue: horizontal plane (no gravity), no damping, pivot (0, 0),
l1 = l2 = 0.2 m, m1 = 0.3 kg, m2 = 0.2 kg, centres of mass at the midpoints, centroidal
inertias m l^2 / 12, tip point mass 0.05 kg, elbow branch sin q2 < 0, springs unloaded at the
stroke centre (x_c, r_y). Units SI, angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

Array = NDArray[Any]

L1 = 0.20
L2 = 0.20
M1 = 0.30
M2 = 0.20
JC1 = M1 * L1**2 / 12.0
JC2 = M2 * L2**2 / 12.0
M_TIP = 0.05

XC = -0.26
AMP = 0.03
TR = 0.36
RY = 0.10


@dataclass(frozen=True)
class Pendubot:
    """A design: the spring stiffnesses [N m/rad], the tip mass [kg] and the task."""

    k_1: float = 0.0
    k_2: float = 0.0
    m_tip: float = M_TIP
    x_c: float = XC
    amplitude: float = AMP
    T_r: float = TR
    r_y: float = RY
    q_rest: tuple[float, float] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "q_rest", tuple(ik(self.x_c, self.r_y)))

    @property
    def mass(self) -> float:
        return M1 + M2 + self.m_tip


@dataclass(frozen=True)
class Weights:
    """The cost weights of the ZeroDynamics FMU's defaults (Q = 100 I, R = 10, S = 10 I)."""

    q_x: float = 100.0
    q_v: float = 100.0
    r: float = 10.0
    s_x: float = 10.0
    s_v: float = 10.0


# ---------------------------------------------------------------------------------------
# Kinematics (the functions take real or complex angles: the complex step runs through them)
# ---------------------------------------------------------------------------------------


def ik(x: float, y: float) -> Array:
    """q = (q1, q2) with the tip at (x, y), on the branch sin q2 < 0."""
    c2 = (x * x + y * y - L1**2 - L2**2) / (2.0 * L1 * L2)
    if not abs(c2) < 1.0:
        raise ValueError(f"the tip cannot reach ({x}, {y}): cos q2 = {c2}")
    q2 = -math.acos(c2)
    q1 = math.atan2(y, x) - math.atan2(L2 * math.sin(q2), L1 + L2 * math.cos(q2))
    return np.array([q1, q2])


def tip(q: Array) -> Array:
    th1, th2 = q[0], q[0] + q[1]
    return np.array([L1 * np.cos(th1) + L2 * np.cos(th2), L1 * np.sin(th1) + L2 * np.sin(th2)])


def _point_jacobians(q: Array) -> list[tuple[str, Array, Array]]:
    """(what, position Jacobian d p/dq (2x2), its rate's building block) of each mass point:
    the rate is d/dt J = sum_j (dJ/dq_j) qd_j, returned as the two 2x2 matrices dJ/dq_j."""
    th1, th2 = q[0], q[0] + q[1]
    c1, s1, c2, s2 = np.cos(th1), np.sin(th1), np.cos(th2), np.sin(th2)

    def arm(a1: float, a2: float) -> tuple[Array, Array]:
        # p = a1 e(th1) + a2 e(th2); dp/dq = [a1 e'(th1) + a2 e'(th2), a2 e'(th2)]
        jac = np.array([[-a1 * s1 - a2 * s2, -a2 * s2], [a1 * c1 + a2 * c2, a2 * c2]])
        # d/dq1 and d/dq2 of jac (th2 depends on both)
        d_q1 = np.array([[-a1 * c1 - a2 * c2, -a2 * c2], [-a1 * s1 - a2 * s2, -a2 * s2]])
        d_q2 = np.array([[-a2 * c2, -a2 * c2], [-a2 * s2, -a2 * s2]])
        return jac, np.stack([d_q1, d_q2])

    return [
        ("link 1", *arm(L1 / 2.0, 0.0)),
        ("link 2", *arm(L1, L2 / 2.0)),
        ("tip", *arm(L1, L2)),
    ]


def tip_jacobian(q: Array) -> tuple[Array, Array]:
    """J = d chi / dq and the two 2x2 matrices dJ/dq_j."""
    _, jac, djac = _point_jacobians(q)[2]
    return jac, djac


_ANGULAR = (np.array([1.0, 0.0]), np.array([1.0, 1.0]))  # d th_i / dq


def mass_matrix(p: Pendubot, q: Array) -> Array:
    masses = (M1, M2, p.m_tip)
    mm = sum(m * jac.T @ jac for m, (_, jac, _) in zip(masses, _point_jacobians(q), strict=True))
    return mm + JC1 * np.outer(_ANGULAR[0], _ANGULAR[0]) + JC2 * np.outer(_ANGULAR[1], _ANGULAR[1])


def velocity_terms(p: Pendubot, q: Array, qd: Array) -> Array:
    """C(q, qd) qd = sum_i m_i J_i^T Jdot_i qd (the centroidal rotations add nothing: the
    angular Jacobians are constant)."""
    masses = (M1, M2, p.m_tip)
    out = np.zeros(2, dtype=np.result_type(q, qd))
    for m, (_, jac, djac) in zip(masses, _point_jacobians(q), strict=True):
        jdot = djac[0] * qd[0] + djac[1] * qd[1]
        out = out + m * jac.T @ (jdot @ qd)
    return out


def spring_torques(p: Pendubot, q: Array) -> Array:
    return np.array([p.k_1 * (q[0] - p.q_rest[0]), p.k_2 * (q[1] - p.q_rest[1])])


def energy(p: Pendubot, q: Array, qd: Array) -> float:
    """Kinetic (1/2 qd' M qd) plus spring energy."""
    kin = 0.5 * float(qd @ mass_matrix(p, q) @ qd)
    dq = np.asarray(q) - np.asarray(p.q_rest)
    return kin + 0.5 * (p.k_1 * dq[0] ** 2 + p.k_2 * dq[1] ** 2)


def joint_state(x: float, y: float, xd: float, yd: float) -> tuple[Array, Array]:
    """(q, qd) of the tip state (x, y, xd, yd)."""
    q = ik(x, y)
    jac, _ = tip_jacobian(q)
    return q, np.linalg.solve(jac, np.array([xd, yd]))


# ---------------------------------------------------------------------------------------
# The constrained dynamics: ydd = 0 solved together with the equations of motion
# ---------------------------------------------------------------------------------------


def constrained(p: Pendubot, q: Array, qd: Array) -> tuple[Array, Any]:
    """(qdd, u) with M qdd + C qd + K (q - q_rest) = (u, 0) and ydd = 0."""
    jac, djac = tip_jacobian(q)
    jdot = djac[0] * qd[0] + djac[1] * qd[1]
    mm = mass_matrix(p, q)
    a = np.zeros((3, 3), dtype=mm.dtype)
    a[0:2, 0:2] = mm
    a[0:2, 2] = [-1.0, 0.0]
    a[2, 0:2] = jac[1]
    b = np.concatenate([-velocity_terms(p, q, qd) - spring_torques(p, q), [-(jdot[1] @ qd)]])
    sol = np.linalg.solve(a, b)
    return sol[0:2], sol[2]


def zd_accel(p: Pendubot, x: float, xd: float) -> tuple[float, float]:
    """(xdd, tau_0) at (x, xd) on y = r_y."""
    q, qd = joint_state(x, p.r_y, xd, 0.0)
    qdd, u = constrained(p, q, qd)
    jac, djac = tip_jacobian(q)
    jdot = djac[0] * qd[0] + djac[1] * qd[1]
    return float(jac[0] @ qdd + jdot[0] @ qd), float(u)


def _static_accel(p: Pendubot, q: Array) -> Any:
    """xdd at rest (qd = 0) as a function of q alone, for the complex step."""
    qdd, _ = constrained(p, q, np.zeros(2, dtype=q.dtype))
    jac, _ = tip_jacobian(q)
    return jac[0] @ qdd


def omega_at(p: Pendubot, x: float, h: float = 1e-20) -> float:
    """d/dx (gamma/alpha) = -d/dx xdd(x, 0) on y = r_y, by complex steps in q."""
    q = ik(x, p.r_y)
    jac, _ = tip_jacobian(q)
    dq_dx = np.linalg.solve(jac, np.array([1.0, 0.0]))
    grad = np.array([float(np.imag(_static_accel(p, q + 1j * h * e)) / h) for e in np.eye(2)])
    return -float(grad @ dq_dx)


def omega(p: Pendubot) -> float:
    """Omega at the centre x0 = x_c (the springs are unloaded there: gamma(x_c) = 0)."""
    return omega_at(p, p.x_c)


# ---------------------------------------------------------------------------------------
# The zero dynamics with the costs, and a direct joint-space simulation as a cross-check
# ---------------------------------------------------------------------------------------


def reference(p: Pendubot, t: float) -> tuple[float, float]:
    w = 2.0 * math.pi / p.T_r
    return p.x_c + p.amplitude * math.cos(w * t), -p.amplitude * w * math.sin(w * t)


def zero_dynamics(
    p: Pendubot,
    weights: Weights | None = None,
    t_end: float | None = None,
    rtol: float = 1e-12,
    atol: float = 1e-14,
) -> dict[str, Any]:
    """The orbit from (x_c + A, 0) with the running costs; accuracy, energy, J1 at t_end."""
    w = weights or Weights()
    t_end = p.T_r if t_end is None else t_end

    def rhs(t: float, z: Array) -> Array:
        xdd, tau = zd_accel(p, float(z[0]), float(z[1]))
        rx, rxd = reference(p, t)
        e, ed = z[0] - rx, z[1] - rxd
        return np.array([z[1], xdd, w.q_x * e * e + w.q_v * ed * ed, tau * tau])

    z0 = np.array([p.x_c + p.amplitude, 0.0, 0.0, 0.0])
    sol = solve_ivp(rhs, (0.0, t_end), z0, method="DOP853", rtol=rtol, atol=atol, dense_output=True)
    if not sol.success:
        raise RuntimeError(f"{p}: zero-dynamics integration failed: {sol.message}")
    x, xd, acc_run, en = (float(v) for v in sol.y[:, -1])
    rx, rxd = reference(p, t_end)
    accuracy = acc_run + w.s_x * (x - rx) ** 2 + w.s_v * (xd - rxd) ** 2
    return {
        "accuracy": accuracy,
        "energy": en,
        "J1": accuracy + w.r * en,
        "x_end": x,
        "xd_end": xd,
        "sol": sol.sol,
    }


def joint_space_orbit(
    p: Pendubot, t_eval: Array, rtol: float = 1e-12, atol: float = 1e-14
) -> dict[str, Array]:
    """The same orbit integrated in (q, qd) with u from the constraint at every step: the
    tip's x(t) and y(t) (y stays at r_y up to the drift of an unstabilised index-2 form)."""
    q0, qd0 = joint_state(p.x_c + p.amplitude, p.r_y, 0.0, 0.0)

    def rhs(t: float, z: Array) -> Array:
        qdd, _ = constrained(p, z[0:2], z[2:4])
        return np.concatenate([z[2:4], qdd])

    sol = solve_ivp(
        rhs, (0.0, float(t_eval[-1])), np.concatenate([q0, qd0]), method="DOP853",
        t_eval=t_eval, rtol=rtol, atol=atol,
    )  # fmt: skip
    chi = np.array([tip(z[0:2]) for z in sol.y.T])
    return {"t": sol.t, "x": chi[:, 0], "y": chi[:, 1]}


def unforced(
    p: Pendubot, state: tuple[float, float, float, float], t_eval: Array, rtol: float = 1e-12
) -> dict[str, Array]:
    """The free plant (u = 0) from a tip state: tip states and energy at t_eval."""
    q0, qd0 = joint_state(*state)

    def rhs(t: float, z: Array) -> Array:
        q, qd = z[0:2], z[2:4]
        qdd = np.linalg.solve(mass_matrix(p, q), -velocity_terms(p, q, qd) - spring_torques(p, q))
        return np.concatenate([qd, qdd])

    sol = solve_ivp(
        rhs, (0.0, float(t_eval[-1])), np.concatenate([q0, qd0]), method="DOP853",
        t_eval=t_eval, rtol=rtol, atol=1e-14,
    )  # fmt: skip
    chi = np.array([tip(z[0:2]) for z in sol.y.T])
    e = np.array([energy(p, z[0:2], z[2:4]) for z in sol.y.T])
    return {"t": sol.t, "x": chi[:, 0], "y": chi[:, 1], "E": e}
