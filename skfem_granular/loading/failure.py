"""Failure of a constrained (strain or arc-length controlled) path: the peak of
τ on the followed path, the stress-control limit (the first local maximum)
and its kind — limit point or bifurcation — from the stability records
(report Chapter 8, §8.2 and §8.4; :mod:`skfem_granular.fe.stability`).
"""
from __future__ import annotations

import numpy as np

from skfem_granular.fe.stability import BIFURCATION_THRESHOLD

__all__ = ["classify"]


def classify(stab, rows, sigma0):
    """The failure record of a constrained path: the peak of τ on the
    followed path, where det K_ff first changed sign (the stress-control
    limit: no equilibrium under a prescribed τ beyond it) and whether that
    point is a limit point or a bifurcation."""
    if not rows:
        return None
    tau = np.array([r["tau"] for r in rows])
    gam = np.array([r["gamma"] for r in rows])
    i = int(np.argmax(tau))
    past = bool(i < len(rows) - 1 and tau[-1] < tau[i])
    out = dict(tau=float(tau[i]), ratio=float(tau[i] / sigma0), gamma=float(gam[i]), step=int(rows[i]["step"]),
               slid_fraction=rows[i]["slid_fraction"], opened=rows[i]["open_fraction"],
               found_by=("maximum of τ along the strain-controlled path, passed "
                         "(τ falls after it)" if past else
                         "largest τ reached; the path ended before τ fell (no peak passed)"),
               peak_passed=past)
    signs = [s["det_sign"] for s in stab]
    change = next((k for k in range(1, len(signs)) if signs[k] is not None and signs[k - 1] is not None
                   and signs[k] != signs[k - 1]), None)
    # the stress-control limit: the first local maximum of τ (beyond it no
    # equilibrium exists under a prescribed, still rising τ)
    j = next((k for k in range(len(tau) - 1) if tau[k + 1] < tau[k]), None)
    if j is not None:
        kind = None
        ml = None
        if change is not None:
            ml = stab[change]["mode_load"]
            kind = "bifurcation" if (ml or 0.0) < BIFURCATION_THRESHOLD else "limit point"
        out["stress_control_limit"] = dict(
            tau=float(tau[j]), ratio=float(tau[j] / sigma0), gamma=float(gam[j]), step=int(rows[j]["step"]),
            found_by="first local maximum of τ along the strain-controlled path (stress control finds no "
                     "equilibrium at a higher τ near it)",
            det_sign_change_gamma=None if change is None else [float(stab[change - 1]["gamma"]),
                                                               float(stab[change]["gamma"])],
            kind=kind, mode_load=ml, threshold=BIFURCATION_THRESHOLD)
    else:
        out["stress_control_limit"] = None
    eig = [(s["step"], s["eig_min"]) for s in stab if s["eig_min"] is not None]
    neg = [st for st, e in eig if e <= 0]
    out["uniqueness_lost_at_step"] = int(neg[0]) if neg else None
    out["eig_min_relative"] = [[int(st), float(e)] for st, e in eig]
    out["det_sign"] = [s["det_sign"] for s in stab]
    return out
