"""How close a front comes to a reference front, in a problem's scaled objective space:
hypervolume ratio (fixed reference point, pymoo), IGD+ and the additive epsilon indicator.

All three are computed in the space the search ranks in (log(1 + f/s), problem.log_scale),
normalized by the reference front's ideal and nadir points, so that no objective's unit
dominates.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from pymoo.indicators.hv import HV

from .archive import Archive, nondominated_mask

BLOCK = 256  # reference points per block: a (BLOCK, front, objectives) array at a time


def nondominated(f: np.ndarray) -> np.ndarray:
    """Indices of the rows of f that no other row weakly dominates (of equal rows, the
    first), in increasing order: one sweep for up to three objectives, else through the
    archive in batches (memory linear in the front)."""
    if f.shape[1] <= 3:
        return np.flatnonzero(nondominated_mask(f))
    archive = Archive(columns=("index", *(f"f{j}" for j in range(f.shape[1]))), n_var=1,
                      n_obj=f.shape[1])  # fmt: skip
    rows = np.hstack([np.arange(len(f), dtype=float)[:, None], f])
    for i in range(0, len(rows), 2000):
        archive.add(rows[i : i + 2000])
    return np.sort(archive.rows[:, 0].astype(int))


def _per_reference(front: np.ndarray, reference: np.ndarray, kind: str) -> np.ndarray:
    """For each reference point z, min over front points a of d(a, z): the additive epsilon
    max_i (a_i - z_i), or the IGD+ distance || max(a - z, 0) || (Ishibuchi et al. 2015)."""
    out = np.empty(len(reference))
    for i in range(0, len(reference), BLOCK):
        diff = front[None, :, :] - reference[i : i + BLOCK, None, :]  # (block, front, obj)
        if kind == "epsilon":
            d = np.max(diff, axis=2)
        else:
            d = np.sqrt(np.sum(np.maximum(diff, 0.0) ** 2, axis=2))
        out[i : i + BLOCK] = np.min(d, axis=1)
    return out


def additive_epsilon(front: np.ndarray, reference: np.ndarray) -> float:
    """The smallest e such that every reference point is weakly dominated by some front point
    shifted by -e (0: the front covers the reference)."""
    return float(np.max(_per_reference(front, reference, "epsilon")))


def igd_plus(front: np.ndarray, reference: np.ndarray) -> float:
    """IGD+: the mean over reference points of the distance to the front counted only where
    the front is worse (pymoo's IGDPlus, in blocks; equal to it,
    tests/orchestration/test_indicators.py)."""
    return float(np.mean(_per_reference(front, reference, "igd+")))


def compare(
    front: np.ndarray,
    reference: np.ndarray,
    hv_reference: Sequence[float],
    scale: Any,
    reference_hypervolume: float | None = None,
) -> dict[str, float]:
    """Indicators of `front` against `reference` (raw objectives; `scale` maps them to the
    search's space, e.g. ProblemSpec.scaled). `reference_hypervolume`: that of the whole
    reference front, when `reference` is a sample of it."""
    s_front, s_ref = scale(front), scale(reference)
    hv = HV(ref_point=scale(np.asarray(hv_reference, dtype=float)))
    hv_front = float(hv(s_front))
    hv_ref = float(hv(s_ref)) if reference_hypervolume is None else reference_hypervolume
    lo, hi = s_ref.min(axis=0), s_ref.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    n_front, n_ref = (s_front - lo) / span, (s_ref - lo) / span
    return {
        "hypervolume": hv_front,
        "hypervolume_reference": hv_ref,
        "hypervolume_ratio": hv_front / hv_ref if hv_ref > 0 else float("nan"),
        "igd_plus": igd_plus(n_front, n_ref),
        "additive_epsilon": additive_epsilon(n_front, n_ref),
    }
