"""Write fmus/core/erk_tables.h: explicit Runge-Kutta pairs that ARKODE 6 does not ship, as
ARKODE Butcher tables (c, A row-major, b, embedded d).

* PD87: Prince and Dormand's RK8(7)13M (J. Comput. Appl. Math. 7, 67-75, 1981), the rational
  coefficients as published: 8th-order solution, 7th-order embedded solution.
* DOP853: Hairer's DOP853 (Solving ODEs I, II.10) as SciPy ships its coefficients, with the
  5th-order embedded solution (ARKODE takes one linear embedding, not DOP853's combined
  3rd/5th-order estimate).

ERKStep 6 reuses the last stage's derivative as the next step's first whenever that stage
sits at c = 1, without checking that its state is the new solution; each table therefore gets
one more stage at c = 1 whose row of A is b (first same as last), which makes the reuse exact.
The script checks the quadrature order conditions b.c^k = 1/(k+1) before writing.

    python tools/make_erk_tables.py > fmus/core/erk_tables.h
"""

from __future__ import annotations

import sys
from fractions import Fraction as F

import numpy as np

PD87_C = [
    0,
    F(1, 18),
    F(1, 12),
    F(1, 8),
    F(5, 16),
    F(3, 8),
    F(59, 400),
    F(93, 200),
    F(5490023248, 9719169821),
    F(13, 20),
    F(1201146811, 1299019798),
    1,
    1,
]
PD87_A = [
    [],
    [F(1, 18)],
    [F(1, 48), F(1, 16)],
    [F(1, 32), 0, F(3, 32)],
    [F(5, 16), 0, F(-75, 64), F(75, 64)],
    [F(3, 80), 0, 0, F(3, 16), F(3, 20)],
    [
        F(29443841, 614563906),
        0,
        0,
        F(77736538, 692538347),
        F(-28693883, 1125000000),
        F(23124283, 1800000000),
    ],
    [
        F(16016141, 946692911),
        0,
        0,
        F(61564180, 158732637),
        F(22789713, 633445777),
        F(545815736, 2771057229),
        F(-180193667, 1043307555),
    ],
    [
        F(39632708, 573591083),
        0,
        0,
        F(-433636366, 683701615),
        F(-421739975, 2616292301),
        F(100302831, 723423059),
        F(790204164, 839813087),
        F(800635310, 3783071287),
    ],
    [
        F(246121993, 1340847787),
        0,
        0,
        F(-37695042795, 15268766246),
        F(-309121744, 1061227803),
        F(-12992083, 490766935),
        F(6005943493, 2108947869),
        F(393006217, 1396673457),
        F(123872331, 1001029789),
    ],
    [
        F(-1028468189, 846180014),
        0,
        0,
        F(8478235783, 508512852),
        F(1311729495, 1432422823),
        F(-10304129995, 1701304382),
        F(-48777925059, 3047939560),
        F(15336726248, 1032824649),
        F(-45442868181, 3398467696),
        F(3065993473, 597172653),
    ],
    [
        F(185892177, 718116043),
        0,
        0,
        F(-3185094517, 667107341),
        F(-477755414, 1098053517),
        F(-703635378, 230739211),
        F(5731566787, 1027545527),
        F(5232866602, 850066563),
        F(-4093664535, 808688257),
        F(3962137247, 1805957418),
        F(65686358, 487910083),
    ],
    [
        F(403863854, 491063109),
        0,
        0,
        F(-5068492393, 434740067),
        F(-411421997, 543043805),
        F(652783627, 914296604),
        F(11173962825, 925320556),
        F(-13158990841, 6184727034),
        F(3936647629, 1978049680),
        F(-160528059, 685178525),
        F(248638103, 1413531060),
        0,
    ],
]
PD87_B = [
    F(14005451, 335480064),
    0,
    0,
    0,
    0,
    F(-59238493, 1068277825),
    F(181606767, 758867731),
    F(561292985, 797845732),
    F(-1041891430, 1371343529),
    F(760417239, 1151165299),
    F(118820643, 751138087),
    F(-528747749, 2220607170),
    F(1, 4),
]
PD87_D = [
    F(13451932, 455176623),
    0,
    0,
    0,
    0,
    F(-808719846, 976000145),
    F(1757004468, 5645159321),
    F(656045339, 265891186),
    F(-3867574721, 1518517206),
    F(465885868, 322736535),
    F(53011238, 667516719),
    F(2, 45),
    0,
]


def square(rows: list[list[float]], s: int) -> np.ndarray:
    a = np.zeros((s, s))
    for i, r in enumerate(rows):
        a[i, : len(r)] = [float(v) for v in r]
    return a


def with_fsal(c: np.ndarray, a: np.ndarray, b: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, ...]:
    s = len(c) + 1
    c2, a2, b2, d2 = np.zeros(s), np.zeros((s, s)), np.zeros(s), np.zeros(s)
    c2[:-1], c2[-1] = c, 1.0
    a2[:-1, :-1], a2[-1, :-1] = a, b
    b2[:-1], d2[:-1] = b, d
    return c2, a2, b2, d2


def check(
    name: str, c: np.ndarray, a: np.ndarray, b: np.ndarray, d: np.ndarray, q: int, p: int
) -> None:
    assert np.abs(a.sum(axis=1) - c).max() < 1e-14, f"{name}: rows of A do not sum to c"
    for k in range(q):
        assert abs(b @ c**k - 1 / (k + 1)) < 1e-14, f"{name}: b fails order condition {k + 1}"
    for k in range(p):
        assert abs(d @ c**k - 1 / (k + 1)) < 1e-14, f"{name}: d fails order condition {k + 1}"


def emit(
    name: str, q: int, p: int, c: np.ndarray, a: np.ndarray, b: np.ndarray, d: np.ndarray
) -> None:
    def arr(v: np.ndarray) -> str:
        return ", ".join(repr(float(x)) for x in v)

    s = len(c)
    print(f"#define {name}_STAGES {s}\n#define {name}_ORDER {q}\n#define {name}_EMBEDDED_ORDER {p}")
    print(f"static const double {name}_C[{s}] = {{{arr(c)}}};")
    print(f"static const double {name}_B[{s}] = {{{arr(b)}}};")
    print(f"static const double {name}_D[{s}] = {{{arr(d)}}};")
    print(f"static const double {name}_A[{s * s}] = {{ /* row-major */")
    for row in a:
        print(f"    {arr(row)},")
    print("};\n")


def main() -> None:
    from scipy.integrate._ivp import dop853_coefficients as dop

    pd = with_fsal(
        np.array([float(v) for v in PD87_C]),
        square(PD87_A, 13),
        np.array([float(v) for v in PD87_B]),
        np.array([float(v) for v in PD87_D]),
    )
    check("PD87", *pd, q=8, p=7)
    b = dop.B.astype(float)
    dp = with_fsal(
        dop.C[:12].astype(float), dop.A[:12, :12].astype(float), b, b - dop.E5[:12].astype(float)
    )
    check("DOP853", *dp, q=8, p=5)
    print("/* Generated by tools/make_erk_tables.py: do not edit. Explicit Runge-Kutta pairs as")
    print(" * ARKODE Butcher tables, each with a first-same-as-last stage appended (see there). */")
    print("#ifndef CORE_ERK_TABLES_H\n#define CORE_ERK_TABLES_H\n")
    emit("PD87", 8, 7, *pd)
    emit("DOP853", 8, 5, *dp)
    print("#endif")


if __name__ == "__main__":
    sys.exit(main())
