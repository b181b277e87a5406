"""An independent model of a two-link arm (a pendubot, an acrobot) for the tests of the generic
kernel: the Lagrangian in joint angles (q1 absolute, q2 relative), every body of link k a mass
m at (along, across) in its frame with centroidal inertia J, springs on q1 and q2, gravity;
mapped to chi = the tip through the forward kinematics. It shares nothing with the kernel's
chain and Kane's equations (fmus/generic/generic_kernel.h)."""

from __future__ import annotations

import math

import numpy as np


def e(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def perp(v: np.ndarray) -> np.ndarray:
    return np.array([-v[1], v[0]])


def arm_minimal_form(arm: dict, chi, chid) -> dict:
    """A two-link arm in joint angles (q1 absolute, q2 relative), every body of link k a mass
    m at (along, across) in its frame with centroidal inertia J; mapped to chi = the tip:
    M_chi = J^-T M_q J^-1, n_chi = J^-T (c - M_q J^-1 Jdot qdot), G_chi = J^-T dV/dq,
    B_chi = J^-T B_q. Independent of the generic kernel's chain and Kane's equations."""
    l1, l2 = arm["l"]
    P = np.array(arm["pivot"])
    d = np.asarray(chi) - P
    rho = np.hypot(*d)
    c2 = (rho**2 - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = arm["branch"] * math.acos(c2)  # sin q2 has the sign of the branch
    q1 = math.remainder(
        math.atan2(d[1], d[0]) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2)), 2 * math.pi
    )
    jac = np.column_stack([l1 * perp(e(q1)) + l2 * perp(e(q1 + q2)), l2 * perp(e(q1 + q2))])
    qd = np.linalg.solve(jac, chid)
    M = np.zeros((2, 2))
    H = 0.0
    dV = np.zeros(2)
    V = 0.0
    g = np.array(arm["gravity"])
    for link, bodies in enumerate(arm["bodies"]):
        for m, along, across, J in bodies:
            r, phi = math.hypot(along, across), math.atan2(across, along)
            if link == 0:
                M[0, 0] += J + m * r * r
                pos = P + r * e(q1 + phi)
                dpos = [r * perp(e(q1 + phi)), np.zeros(2)]
            else:
                cc, ss = math.cos(q2 + phi), math.sin(q2 + phi)
                M[0, 0] += J + m * (l1 * l1 + r * r + 2 * l1 * r * cc)
                M[0, 1] += J + m * (r * r + l1 * r * cc)
                M[1, 1] += J + m * r * r
                H += m * l1 * r * ss
                pos = P + l1 * e(q1) + r * e(q1 + q2 + phi)
                dpos = [l1 * perp(e(q1)) + r * perp(e(q1 + q2 + phi)), r * perp(e(q1 + q2 + phi))]
            V -= m * g @ pos
            dV -= m * np.array([g @ dpos[0], g @ dpos[1]])
    M[1, 0] = M[0, 1]
    c = np.array([-H * (2 * qd[0] * qd[1] + qd[1] ** 2), H * qd[0] ** 2])
    q = np.array([q1, q2])
    for (k, rest), i in zip(arm["springs"], (0, 1), strict=True):
        w = math.remainder(q[i] - rest, 2 * math.pi)
        dV[i] += k * w
        V += 0.5 * k * w * w
    jd_qd = -(l1 * e(q1) * qd[0] ** 2 + l2 * e(q1 + q2) * (qd[0] + qd[1]) ** 2)
    jinv = np.linalg.inv(jac)
    Mc = jinv.T @ M @ jinv
    n = jinv.T @ (c - M @ jinv @ jd_qd)
    G = jinv.T @ dV
    B = jinv.T @ np.eye(2)[arm["actuated"]]
    f = -np.linalg.solve(Mc, n + G)
    gg = np.linalg.solve(Mc, B)
    return {
        "M": Mc.ravel(),
        "n": n,
        "G": G,
        "B": B,
        "f": f,
        "g": gg,
        "q": [q1, q2],
        "kinetic": 0.5 * qd @ M @ qd,
        "potential": V,
    }


def arm_of(values: dict[str, float], gravity=(0.0, 0.0), across=0.0, actuated=0) -> dict:
    return {
        "l": (values["l_1"], values["l_2"]),
        "pivot": (values["O_x"], values["O_y"]),
        "branch": -1,
        "gravity": gravity,
        "bodies": [
            [(values["m_1"], values["l_1"] / 2, across, values["Jc_1"])],
            [
                (values["m_2"], values["l_2"] / 2, across, values["Jc_2"]),
                (values["m_tip"], values["l_2"], 0.0, 0.0),
            ],
        ],
        "springs": [(values["k_1"], values["q1_rest"]), (values["k_2"], values["q2_rest"])],
        "actuated": actuated,
    }
