"""What a 3-D load path records: the history row of every converged step of
a box of cubic arrays, and the small-strain moduli G_max and K_max of the
box (the 3-D counterpart of :mod:`skfem_granular.loading.history`; the
array law is report §5.1, Eqs. 18–21, the moduli those of §5 and Chapter 9).

Units: stress kgf/cm², strain dimensionless.  Row fields: sxx … sxy (the
applied FE stress, Voigt order [xx, yy, zz, yz, xz, xy]) and exx … gxy (the
volume-averaged FE strain, engineering shear) tension positive; p, q,
eps_z, eps_vol, eps_q compression positive (p = σ_kk/3 of the applied
stress, q = |σz − (σx + σy)/2| of the axisymmetric paths, eps_z = −ε_zz,
eps_vol = −ε_kk, eps_q = (2/3)|ε_z − (ε_x + ε_y)/2|, all from the unloaded
spheres: the Hertz strain of the consolidation included).

A path whose principal axes are those of
:mod:`skfem_granular.loading.axes3d` (σ1 along d1 at α from z in the x–z
plane, σ2 along y, σ3 along d3) appends :data:`AXES3D_COLUMNS` to its rows
(:func:`observer_3d_axes`): τ = (σ1 − σ3)/2 of the applied load, γ = ε1 − ε3,
σ1, σ2, σ3 and ε1, ε2, ε3, compression positive along d1, d2, d3; its shear
modulus at α is probed by :func:`shear_modulus_3d`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skfem_granular.fe import voigt
from skfem_granular.fe.newton import NewtonFailure
from skfem_granular.fe.stepping import LoadHistory
from skfem_granular.loading.axes3d import directions_3d, gamma_weights_3d, lode_stresses, principal_strains_3d, principal_to_fe_3d
from skfem_granular.loading.history import CyclicShearHistory

__all__ = ["HISTORY3D_COLUMNS", "HISTORY3D_UNITS", "History3D", "observer_3d", "small_strain_moduli_3d",
           "isotropic_stress", "MODULUS_PROBE", "AXES3D_COLUMNS", "AXES3D_UNITS", "observer_3d_axes",
           "shear_modulus_3d", "CyclicShearHistory3D"]

HISTORY3D_COLUMNS = ["step", "p", "q", "sxx", "syy", "szz", "syz", "sxz", "sxy",
                     "exx", "eyy", "ezz", "gyz", "gxz", "gxy", "eps_z", "eps_vol", "eps_q",
                     "slid_fraction", "open_fraction", "iterations", "residual"]

_FE = "FE signs: tension positive"
_CP = "compression positive"
_S = ("xx", "yy", "zz", "yz", "xz", "xy")
_E = ("exx", "eyy", "ezz", "gyz", "gxz", "gxy")
#: Unit, sign and meaning of every row field (a 3-D run's ``history_units.json``).
HISTORY3D_UNITS = {
    "step": dict(unit="-", sign="", description="step number; 0 is the consolidated isotropic start"),
    "p": dict(unit="kgf/cm²", sign=_CP, description="mean applied stress p = (σx + σy + σz)/3"),
    "q": dict(unit="kgf/cm²", sign="", description="deviator q = |σz − (σx + σy)/2| of the applied stress "
                                                   "(triaxial: σ1 − σ3)"),
    **{f"s{c}": dict(unit="kgf/cm²", sign=_FE, description=f"applied stress σ{c}") for c in _S},
    **{e: dict(unit="-", sign=_FE, description=("volume-averaged strain ε" if e[0] == "e" else
                                               "volume-averaged engineering shear strain γ") + e[1:])
       for e in _E},
    "eps_z": dict(unit="-", sign=_CP, description="axial strain ε_z = −ε_zz"),
    "eps_vol": dict(unit="-", sign=_CP, description="volumetric strain ε_vol = −(εxx + εyy + εzz)"),
    "eps_q": dict(unit="-", sign="", description="deviatoric strain (2/3)|ε_z − (ε_x + ε_y)/2|"),
    "slid_fraction": dict(unit="-", sign="", description="fraction of elements with a sliding contact"),
    "open_fraction": dict(unit="-", sign="", description="fraction of elements with an open contact"),
    "iterations": dict(unit="-", sign="", description="Newton iterations of the step (0 at step 0)"),
    "residual": dict(unit="-", sign="", description="last relative Newton residual of the step (0 at step 0)"),
}

_AX = "compression positive, along the path's axes d1, d2, d3 at α"
#: The columns a path along the axes at α appends to :data:`HISTORY3D_COLUMNS` (:func:`observer_3d_axes`).
AXES3D_COLUMNS = ["tau", "gamma", "sigma1", "sigma2", "sigma3", "eps1", "eps2", "eps3"]
#: Unit, sign and meaning of :data:`AXES3D_COLUMNS`.
AXES3D_UNITS = {
    "tau": dict(unit="kgf/cm²", sign="", description="τ = (σ1 − σ3)/2 of the applied load"),
    "gamma": dict(unit="-", sign=_AX, description="γ = eps1 − eps3"),
    **{f"sigma{i}": dict(unit="kgf/cm²", sign=_AX, description=f"applied stress along d{i} (σ{i})")
       for i in (1, 2, 3)},
    **{f"eps{i}": dict(unit="-", sign=_AX, description=f"volume-averaged strain along d{i}") for i in (1, 2, 3)},
}

#: The probe of :func:`small_strain_moduli_3d`, relative to the mean stress.
MODULUS_PROBE = 1e-4


@dataclass
class History3D(LoadHistory):
    """A 3-D path's history and the small-strain moduli of the box (kgf/cm²;
    None if a probe did not converge) at the mean stress ``moduli_p``."""
    G_max: float | None = None
    K_max: float | None = None
    moduli_p: float | None = None


@dataclass
class CyclicShearHistory3D(CyclicShearHistory):
    """Cyclic shear of a 3-D box: the loop measures of
    :class:`~skfem_granular.loading.history.CyclicShearHistory` (G_max the
    shear modulus at α, :func:`shear_modulus_3d`), and K_max (kgf/cm²) at
    the mean stress ``moduli_p``."""
    K_max: float | None = None
    moduli_p: float | None = None


def isotropic_stress(p):
    """FE stress (6,) of the isotropic compression p (kgf/cm², > 0)."""
    return 0.0 - float(p) * voigt.kronecker(3)         # +0.0 shears


def observer_3d(solver):
    """The ``observe`` callback of :func:`skfem_granular.fe.stepping.march`
    for a 3-D box: the row of the committed state (:data:`HISTORY3D_COLUMNS`)
    and the elements with a sliding contact."""

    def observe(step, tau, sig_fe, rec):
        s = np.asarray(sig_fe, dtype=float)
        em = solver.mean_strain()
        st = solver.material.fields()
        slip_el = st["slip"].any(axis=(0, 2))
        open_el = st["open"].any(axis=(0, 2))
        ex, ey, ez = -em[0], -em[1], -em[2]
        row = dict(step=step, p=-(s[0] + s[1] + s[2]) / 3.0, q=abs(-s[2] + 0.5 * (s[0] + s[1])),
                   **{f"s{c}": float(v) for c, v in zip(_S, s)}, **{e: float(v) for e, v in zip(_E, em)},
                   eps_z=ez, eps_vol=ex + ey + ez, eps_q=abs(2.0 / 3.0 * (ez - 0.5 * (ex + ey))),
                   slid_fraction=float(slip_el.mean()), open_fraction=float(open_el.mean()),
                   iterations=rec["iterations"], residual=max(rec["residuals"][-1], 0.0))
        return row, slip_el

    return observe


def _probe(solver, base, d):
    """Mean FE strain of the trial state under base + d (reverted)."""
    solver.solve_step(base + d)
    e = solver.mean_strain("trial")
    solver.revert()
    return e


def small_strain_moduli_3d(solver, p, probe=MODULUS_PROBE):
    """(G_max, K_max) of the committed isotropic state p (kgf/cm²) by central
    differences of trial increments (each reverted: the history is
    untouched):

    * G_max = τ/γ of a pure-shear probe in the x–z plane, σz = p ± τ,
      σx = p ∓ τ, σy = p, τ = probe·p, with γ = ε_z − ε_x (compression
      positive): G_max = 2τ / (γ(+τ) − γ(−τ));
    * K_max = Δp/Δε_vol of an isotropic probe p ± Δp, Δp = probe·p:
      K_max = 2Δp / (ε_vol(+Δp) − ε_vol(−Δp)).

    For an isotropic aggregate G_max is the shear modulus; for one array in
    its axes it is (C11 − C12)/2 and K_max = (C11 + 2C12)/3.  K_max is the
    tangent to O(probe²) (the Hertz law is smooth); G_max is the secant of
    the contacts' virgin tangential curve (Mindlin, report Eqs. 9–17: δ ∝
    1 − (1 − T/fN)^(2/3) is not smooth at T = 0), below the tangent by a
    fraction ≈ probe/(6f) (3·10⁻⁵ at f = 0.5), as the 2-D probe of
    :func:`~skfem_granular.loading.history.small_strain_shear_modulus`.  A
    probe that does not converge gives None."""
    base = isotropic_stress(p)
    d = probe * float(p)
    shear = np.zeros(6)
    shear[2], shear[0] = -d, d                       # FE: σz = p + τ (compression), σx = p − τ
    out = []
    for delta, measure in ((shear, lambda e: -e[2] + e[0]), (-d * voigt.kronecker(3), lambda e: -e[:3].sum())):
        try:
            ep, em = _probe(solver, base, delta), _probe(solver, base, -delta)
        except NewtonFailure:
            solver.revert()
            out.append(None)
            continue
        out.append(2.0 * d / (measure(ep) - measure(em)))
    return out[0], out[1]


def observer_3d_axes(solver, alpha):
    """:func:`observer_3d` with :data:`AXES3D_COLUMNS` appended: τ as the
    control passes it (τ = (σ1 − σ3)/2 of the applied load), σ1, σ2, σ3
    of the applied stress along d1, d2, d3 at α, ε1, ε2, ε3 of the
    volume-averaged strain and γ = ε1 − ε3 (compression positive)."""
    base = observer_3d(solver)
    d = directions_3d(alpha)

    def observe(step, tau, sig_fe, rec):
        row, slip_el = base(step, tau, sig_fe, rec)
        S = -voigt.voigt_to_stress(np.asarray(sig_fe, dtype=float))
        e1, e2, e3 = principal_strains_3d(solver.mean_strain(), alpha)
        row.update(tau=float(tau), gamma=e1 - e3, **{f"sigma{i + 1}": float(di @ S @ di) for i, di in enumerate(d)},
                   eps1=e1, eps2=e2, eps3=e3)
        return row, slip_el

    return observe


def shear_modulus_3d(solver, p, alpha, probe=MODULUS_PROBE):
    """G_max = τ/γ (kgf/cm²) of the committed isotropic state p at the axes
    of α: central differences of the trial increments ±τ, τ = probe·p, of
    the pure shear σ1 = p + τ (along d1), σ2 = p, σ3 = p − τ (the Lode
    stresses at b = 1/2, :func:`~skfem_granular.loading.axes3d.lode_stresses`),
    each reverted; γ = ε1 − ε3 (:func:`~skfem_granular.loading.axes3d.gamma_weights_3d`):
    G_max = 2τ / (γ(+τ) − γ(−τ)).  At α = 0 it is the G_max of
    :func:`small_strain_moduli_3d`; the secant of the virgin tangential curve
    as there.  None if a probe does not converge."""
    tau = probe * float(p)
    w = gamma_weights_3d(alpha)
    base = isotropic_stress(p)
    try:
        ep = w @ _probe(solver, base, principal_to_fe_3d(*lode_stresses(p, tau, 0.5), alpha) - base)
        em = w @ _probe(solver, base, principal_to_fe_3d(*lode_stresses(p, -tau, 0.5), alpha) - base)
    except NewtonFailure:
        solver.revert()
        return None
    return 2.0 * tau / (ep - em)
