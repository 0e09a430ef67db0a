"""What a load path records: the history row of every converged step, the
results some paths add (G_max, Poisson's ratio, loop measures, moduli) and
the small-strain probe of G_max (report Chapters 8–9).

Units: stress kgf/cm², strain dimensionless.  Row fields: sxx syy sxy (the
applied FE stress) and exx eyy gxy (the mean FE strain) tension positive;
sigma1 sigma2 eps1 eps2 gamma tau compression positive along the path's
axes (:mod:`skfem_granular.loading.axes`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from skfem_granular.fe.newton import NewtonFailure
from skfem_granular.fe.stepping import LoadHistory
from skfem_granular.loading.axes import directions, principal_strains, principal_to_fe

__all__ = ["HISTORY_COLUMNS", "HISTORY_UNITS", "LoadHistory", "ShearHistory", "BiaxialHistory", "CyclicIsotropicHistory",
           "CyclicShearHistory", "ModuliHistory", "ModulusReductionHistory", "observer", "hertz_strain", "small_strain_shear_modulus"]

HISTORY_COLUMNS = ["step", "tau", "sxx", "syy", "sxy", "exx", "eyy", "gxy", "sigma1", "sigma2",
                   "eps1", "eps2", "gamma", "slid_fraction", "open_fraction", "iterations", "residual"]

_FE = "FE signs: tension positive"
_CP = "compression positive, along the path's axes at α"
#: Unit, sign and meaning of every row field (a run's ``history_units.json``).
HISTORY_UNITS = {
    "step": dict(unit="-", sign="", description="step number; 0 is the consolidated isotropic start"),
    "tau": dict(unit="kgf/cm²", sign="", description="τ = (σ1 − σ2)/2 of the applied load"),
    "sxx": dict(unit="kgf/cm²", sign=_FE, description="applied stress σxx"),
    "syy": dict(unit="kgf/cm²", sign=_FE, description="applied stress σyy"),
    "sxy": dict(unit="kgf/cm²", sign=_FE, description="applied stress σxy"),
    "exx": dict(unit="-", sign=_FE, description="area-averaged strain εxx"),
    "eyy": dict(unit="-", sign=_FE, description="area-averaged strain εyy"),
    "gxy": dict(unit="-", sign=_FE, description="area-averaged engineering shear strain γxy"),
    "sigma1": dict(unit="kgf/cm²", sign=_CP, description="applied stress along d1 (σ1)"),
    "sigma2": dict(unit="kgf/cm²", sign=_CP, description="applied stress along d2 (σ2)"),
    "eps1": dict(unit="-", sign=_CP, description="mean strain along d1"),
    "eps2": dict(unit="-", sign=_CP, description="mean strain along d2"),
    "gamma": dict(unit="-", sign=_CP, description="γ = eps1 − eps2"),
    "slid_fraction": dict(unit="-", sign="", description="fraction of elements with a sliding point"),
    "open_fraction": dict(unit="-", sign="", description="fraction of elements with an open contact"),
    "iterations": dict(unit="-", sign="", description="Newton iterations of the step (0 at step 0)"),
    "residual": dict(unit="-", sign="", description="last relative Newton residual of the step (0 at step 0)"),
}


@dataclass
class ShearHistory(LoadHistory):
    """Pure shear: and G_max (kgf/cm²) of a 1e-4 σ0 probe at the start (None
    if the probe did not converge)."""
    G_max: float | None = None


@dataclass
class BiaxialHistory(LoadHistory):
    """Biaxial: Poisson's ratio ν = −Δε2/Δε1 at every step (None without steps)."""
    poisson: np.ndarray | None = None


@dataclass
class CyclicIsotropicHistory(LoadHistory):
    """Cyclic isotropic: |Δε_v| over each full cycle / the ε_v range."""
    loop_closure: list = field(default_factory=list)


@dataclass
class CyclicShearHistory(LoadHistory):
    """Cyclic shear: per-cycle loop measures, G_max (kgf/cm²) and the first
    cycle from which the damping changes by < 1e-3 (None: never)."""
    cycles: list = field(default_factory=list)
    G_max: float | None = None
    stable_from: int | None = None


@dataclass
class ModulusReductionHistory(LoadHistory):
    """Modulus reduction: one dict per strain amplitude γ_c (G_sec in
    kgf/cm², G_sec/G_max, damping, status, the loop measures of every cycle)
    and G_max (kgf/cm²) of the small-strain probe (None: it did not converge)."""
    amplitudes: list = field(default_factory=list)
    G_max: float | None = None


@dataclass
class ModuliHistory(LoadHistory):
    """Constrained moduli: one dict per stress ratio K (D11, D22 in kgf/cm²
    and their ratios to K = 1)."""
    moduli: list = field(default_factory=list)
    probe_sign: str = "central"


def observer(solver, alpha):
    """The ``observe`` callback of :func:`skfem_granular.fe.stepping.march`
    for a path whose axes are at α: the history row of the committed state
    and the elements with a sliding point."""
    d1, d2 = directions(alpha)

    def observe(step, tau, sig_fe, rec):
        em = solver.mean_strain()
        S = -np.array([[sig_fe[0], sig_fe[2]], [sig_fe[2], sig_fe[1]]])
        st = solver.material.fields()
        n_el = solver.material.n_el
        # cells report the flags they have: sliding ("slip") and open contacts ("open_*")
        slip_el = st["slip"].any(axis=1) if "slip" in st else np.zeros(n_el, dtype=bool)
        open_el = np.zeros(n_el, dtype=bool)
        for name in (k for k in st if k.startswith("open")):
            open_el |= np.asarray(st[name], dtype=bool).any(axis=1)
        e1, e2 = principal_strains(em, alpha)
        row = dict(step=step, tau=tau, sxx=sig_fe[0], syy=sig_fe[1], sxy=sig_fe[2],
                   exx=em[0], eyy=em[1], gxy=em[2], sigma1=d1 @ S @ d1, sigma2=d2 @ S @ d2,
                   eps1=e1, eps2=e2, gamma=e1 - e2, slid_fraction=float(slip_el.mean()),
                   open_fraction=float(open_el.mean()), iterations=rec["iterations"],
                   residual=max(rec["residuals"][-1], 0.0))
        return row, slip_el

    return observe


def hertz_strain(solver):
    """FE strain εxx of the committed isotropic start (negative)."""
    return float(solver.material.initial_strain)


def small_strain_shear_modulus(solver, sigma0, alpha, probe=1e-4):
    """G_max = τ/γ for a trial pure-shear increment τ = probe·σ0 from the
    committed state (reverted: history untouched); None if it does not converge."""
    tau = probe * sigma0
    try:
        solver.solve_step(principal_to_fe(sigma0 + tau, sigma0 - tau, alpha))
    except NewtonFailure:
        solver.revert()
        return None                                   # reported as G_max = null
    e1, e2 = principal_strains(solver.mean_strain("trial"), alpha)
    solver.revert()
    c1, c2 = principal_strains(solver.mean_strain(), alpha)
    return tau / ((e1 - e2) - (c1 - c2))
