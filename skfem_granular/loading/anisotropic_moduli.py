"""Small-strain tangent and wave velocities of a 3-D box of cubic arrays under
anisotropic principal stress (report Ch. 2, Eqs. 3–5; §5.1, Eqs. 22–23;
§9.3, Fig. 70): keys, runner, summary, PVD clock; the Christoffel
velocities along the principal axes and the power-law fit of V against
the principal stresses (:func:`fit_exponents`).

Units kgf, cm, kgf/cm² (moduli and stresses), g/cm³ (density), m/s
(velocities).  Stresses compression positive; the FE quantities (Voigt
[xx, yy, zz, yz, xz, xy], engineering shear strain) tension positive; a
compliance or stiffness does not depend on that sign (both sides flip).

The path, per state (σx, σy, σz) (one run per state):

1. **consolidation**: the box is set isotropic at p = (σx + σy + σz)/3
   (exact) and the deviator is applied proportionally at constant p,
   σ(λ) = p + λ(σ − p), λ from 0 to 1 in the scene's stress steps;
2. **loading-sign tangent**: from the consolidated state, six one-sided
   trial probes (each reverted), Δσ = g_k Δ_L e_k of the size of the
   reversal, Δ_L = ``reversal`` × p (if a probe does not converge all six
   are taken again at 2 and then 10 Δ_L, :data:`LOADING_PROBES`; the size
   used is reported as ``probe_size``, and ``loading`` is None when none
   converged).  Newton stalls on these probes where contacts enter slip: on
   the icosahedral 5×4×3 box at 10⁻⁴ p a shear probe stalled at a relative
   residual of 7·10⁻⁸ (σ = (0.7, 0.7, 1.0)) while the same probe at 10⁻³ p
   converged to 10⁻¹⁵, and at σ = (1.0, 0.7, 1.4) the σx and σyz probes
   stalled at 10⁻³ and 2·10⁻³ p and converged at 10⁻² p:
   for a normal component g_k continues the consolidation deviator (more
   compression where σ_k > p, less where σ_k < p, more where σ_k = p), for a
   shear component g_k = +1.  Contacts that a probe loads further slide or
   soften along their virgin Mindlin curve (report Eqs. 9–17): this tangent
   includes slip (the "appropriate sign" of Fig. 70 matters);
3. **reversal**: the deviator is unloaded by ``reversal`` × p along −(σ − p)
   (the largest component moves by that amount) and committed: every contact
   whose tangential force the consolidation raised now starts a reversal
   branch;
4. **elastic tangent**: from the reversed state, central differences of
   trial probes ±Δ e_k of the six components (each reverted).  With Δ a
   small fraction of the reversal (``probe`` ≪ ``reversal``) every contact
   stays inside its reversal memory, and the response is the elastic one:
   Hertz in the normal direction and Mindlin's initial tangential stiffness,
   to a relative error of the order of the reversal over 6fN (the unloading
   branch softens away from its start; measured on one rotated array at
   σ = (0.7, 1.0, 1.4): ‖C − C_elastic‖/‖C_elastic‖ = 0.08 × ``reversal``
   for reversals 10⁻²…10⁻³, the same with probes of 10⁻⁴ and 10⁻⁵ p, i.e.
   8·10⁻⁵ at the default 10⁻³; contacts with no tangential force — one
   array in its axes, an isotropic state — are on the virgin curve, whose
   secant over Δ is below the tangent by ≈ Δ/(6fσ_ii) = 3·10⁻⁵).  The
   probed stress is the reversed one (the largest deviator component
   10⁻³ p nearer p), reported as ``stress`` and used in the fits.  The
   velocities are those of this elastic tangent (a wave is a small
   oscillation about the state; the report's "unloading probes are
   elastic").

Moduli (of the stiffness C = S⁻¹ of the measured 6 × 6 compliance S):
D_a = C_aa (the constrained modulus: σ_aa/ε_aa with the other strains
held) and G_ab = C of the shear pair (σ_ab/γ_ab).  Velocities from the
Christoffel equation for a plane wave along the principal axis a, Γ_ik =
C_iaka/ρ (of the symmetric part of C): for an orthotropic tangent
V_p = √(C_aa/ρ) and V_s(a, b) = √(C_abab/ρ) (propagation a, polarisation
b); in general the eigenvector nearest to a is the (quasi-)P wave and the
other two are assigned to the axis they are nearest to.  ρ is the bulk
density of the sc packing, ρ = ρ_s(1 − n_sc) = ρ_s π/6 = 1.3875 g/cm³ for
quartz spheres (ρ_s = 2.65 g/cm³): the report's material presets carry no
density, and a velocity exponent does not depend on ρ.

Closed form (report Eqs. 22–23, :func:`~skfem_granular.packings.regular_arrays.sc_moduli`):
one array in its axes under principal stresses along them has D_i ∝
σ_ii^(1/3) (V_p ∝ σ_a^(1/6)) and G_ij ∝ σ_ii^(1/3)σ_jj^(1/3)/(σ_ii^(1/3) +
σ_jj^(1/3)), independent of σ_kk.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from skfem_granular.fe.newton import NewtonFailure
from skfem_granular.fe.stepping import StepControl
from skfem_granular.io.vtk import LoadClock
from skfem_granular.key_types import Stepping, key_error, real, values
from skfem_granular.loading.history3d import MODULUS_PROBE, History3D, isotropic_stress, observer_3d
from skfem_granular.loading.legs import stress_leg
from skfem_granular.loading.registry import Control, LoadPath, Stress, register, stress_only
from skfem_granular.packings.regular_arrays import DYN_CM2_PER_KGF_CM2, POROSITY, QUARTZ_DENSITY_G_CM3

__all__ = ["AnisotropicModuliLoading", "AnisotropicModuliHistory", "anisotropic_moduli", "consolidate",
           "probe_compliance", "loading_signs", "principal_fe", "moduli_of", "christoffel_velocities",
           "fit_exponents", "velocity_record", "sc_density", "REVERSAL", "LOADING_PROBES", "AXES", "SHEAR_OF"]

#: The reversal of the consolidation deviator before the elastic probes (and the size of the
#: loading-sign probes), relative to p.
REVERSAL = 1e-3
AXES = ("x", "y", "z")
#: The sizes of the loading-sign probes tried in turn, in units of the reversal × p.
LOADING_PROBES = np.array([1.0, 2.0, 10.0])
#: FE Voigt index of the shear of the axis pair (a, b).
SHEAR_OF = {frozenset((1, 2)): 3, frozenset((0, 2)): 4, frozenset((0, 1)): 5}
_UNITS = {"stress": "kgf/cm², compression positive", "moduli": "kgf/cm²", "compliance": "cm²/kgf (FE Voigt "
          "order xx, yy, zz, yz, xz, xy; engineering shear strain)", "density": "g/cm³", "velocity": "m/s"}

State = values(Stress, scalar_ok=False, min_len=3, max_len=3, as_tuple=True, what="[σx, σy, σz]")


@dataclass
class AnisotropicModuliHistory(History3D):
    """The history of one state and its ``moduli`` (:func:`anisotropic_moduli`)."""
    moduli: dict = field(default_factory=dict)


class AnisotropicModuliLoading(Stepping):
    """The small-strain tangent and wave velocities of a 3-D box at
    principal stresses (σx, σy, σz), one run per state."""
    path: Literal["anisotropic-moduli"] = "anisotropic-moduli"
    states: values(State, scalar_ok=False, unique=True, what="one run per state") = Field(
        description="principal stresses [σx, σy, σz] of each run, kgf/cm², compression positive")
    probe: real(gt=0.0, le=1e-2, unit="Δσ/p") = Field(MODULUS_PROBE, description="probe increment relative to "
                                                                              "the mean stress p")
    reversal: real(gt=0.0, le=0.1, unit="relative to p") = Field(
        REVERSAL, description="reversal of the consolidation deviator before the elastic probes, relative to p "
                              "(largest component), and the size of the loading-sign probes; at least 10 × probe")
    sphere_density: real(gt=0.0, le=30.0, unit="g/cm³") = Field(
        QUARTZ_DENSITY_G_CM3, description="density ρ_s of the spheres; the packing's density is ρ_s(1 − n_sc)")
    control: Control = Field("stress", description="must be 'stress' (stress probes)")

    @model_validator(mode="after")
    def _checks(self):
        stress_only(self, "anisotropic-moduli")
        if self.reversal < 10.0 * self.probe:
            raise key_error("reversal", f"must be at least 10 × loading.probe = {10 * self.probe:g} (the elastic "
                            f"probes must stay inside the reversal), got {self.reversal!r}", ">= 10 × probe")
        return self


def sc_density(sphere_density=QUARTZ_DENSITY_G_CM3):
    """Bulk density of the sc packing, ρ_s(1 − n_sc) = ρ_s π/6 (g/cm³)."""
    return float(sphere_density) * (1.0 - POROSITY["sc"])


def _check_state(sigma):
    s = np.asarray(sigma, dtype=float)
    if s.shape != (3,) or not np.all(np.isfinite(s)) or np.any(s <= 0.0):
        raise ValueError(f"loading.states: each state must be [σx, σy, σz], three finite numbers > 0 "
                         f"(kgf/cm², compression positive), got {sigma!r}")
    return s


def principal_fe(sigma):
    """FE stress (6,) of the compressive principal stresses (σx, σy, σz)."""
    s = np.zeros(6)
    s[:3] = -np.asarray(sigma, dtype=float)
    return s


def consolidate(solver, sigma, ctl: StepControl, on_step=None):
    """Isotropic p = mean(σ) (exact), then σ(λ) = p + λ(σ − p) at constant p
    to λ = 1 (stress control).  Returns the LoadHistory of the leg."""
    s = _check_state(sigma)
    p = float(s.mean())
    solver.set_isotropic(p)
    s0, s1 = isotropic_stress(p), principal_fe(s)
    return stress_leg(solver, lambda lam: s0 + lam * (s1 - s0), 1.0, ctl, 1.0, 0.0, on_step=on_step,
                      label="anisotropic-moduli", tau_of=lambda lam: lam, observe=observer_3d(solver))


def _trial_strain(solver, s):
    solver.solve_step(s)
    e = solver.mean_strain("trial")
    solver.revert()
    return e


def probe_compliance(solver, base_fe, d, signs=None):
    """The 6 × 6 compliance (FE Voigt, engineering shear; cm²/kgf) of the
    committed state at the FE stress ``base_fe`` by trial probes of size d
    (kgf/cm²) of each component, each reverted.  ``signs`` None: central
    differences (ε(+d) − ε(−d))/(2d); else one-sided probes g_k d (FE signs)
    against the committed strain."""
    S = np.empty((6, 6))
    e0 = solver.mean_strain()
    for k in range(6):
        dk = np.zeros(6)
        if signs is None:
            dk[k] = d
            S[:, k] = (_trial_strain(solver, base_fe + dk) - _trial_strain(solver, base_fe - dk)) / (2.0 * d)
        else:
            dk[k] = signs[k] * d
            S[:, k] = (_trial_strain(solver, base_fe + dk) - e0) / dk[k]
    return S


def loading_signs(sigma):
    """FE signs g_k of the loading-sign probes (module docstring): a normal
    component continues the deviator σ − p (compression positive), a shear +1."""
    s = np.asarray(sigma, dtype=float)
    dev = s - s.mean()
    g = np.ones(6)
    g[:3] = np.where(dev < -1e-12 * s.mean(), 1.0, -1.0)     # FE: −1 is more compression
    return g


def _voigt_of(i, j):
    return i if i == j else SHEAR_OF[frozenset((i, j))]


def christoffel_velocities(C, rho):
    """(V_p (3,), V_s (3, 3) with [a, b] = propagation a, polarisation b;
    diagonal nan) in m/s of the stiffness C (kgf/cm², FE Voigt) and density
    ρ (g/cm³), for plane waves along x, y, z: the eigenvalues of Γ_ik =
    C_iaka/ρ of the symmetric part of C, each eigenvector assigned to the
    axis it is nearest to (a (nearly) degenerate S pair whose polarisations
    are mixed: the larger eigenvalue to the axis b of the larger Γ_bb)."""
    Cs = 0.5 * (C + C.T)
    vp = np.empty(3)
    vs = np.full((3, 3), np.nan)
    scale = DYN_CM2_PER_KGF_CM2 / float(rho)          # kgf/cm² → dyn/cm², / (g/cm³) → (cm/s)²
    for a in range(3):
        G = np.array([[Cs[_voigt_of(i, a), _voigt_of(k, a)] for k in range(3)] for i in range(3)])
        w, v = np.linalg.eigh(G)
        m_p = int(np.argmax(np.abs(v[a])))                  # the (quasi-)P wave: polarisation nearest to a
        if int(np.argmax(np.abs(v[:, m_p]))) != a:
            raise RuntimeError(f"no Christoffel polarisation along {AXES[a]} is near it (P wave): {v}")
        ms = [m for m in range(3) if m != m_p]
        owner = [int(np.argmax(np.abs(v[:, m]))) for m in ms]
        if sorted(owner) == sorted(set(owner)) and a not in owner:
            pairs = zip(ms, owner)
        else:        # (nearly) degenerate S pair, polarisations mixed: the larger to the larger Γ_bb
            b, c = [i for i in range(3) if i != a]
            lo, hi = sorted(ms, key=lambda m: w[m])
            pairs = ((hi, b), (lo, c)) if G[b, b] >= G[c, c] else ((hi, c), (lo, b))
        vp[a] = math.sqrt(max(w[m_p], 0.0) * scale) / 100.0
        for m, b in pairs:
            vs[a, b] = math.sqrt(max(w[m], 0.0) * scale) / 100.0
    return vp, vs


def moduli_of(S, rho):
    """Stiffness, D_x, D_y, D_z (C_aa), G_yz, G_xz, G_xy (the shear diagonal),
    the asymmetry ‖C − Cᵀ‖/‖C‖ and the Christoffel velocities of the
    compliance S (cm²/kgf) at density ρ (g/cm³)."""
    C = np.linalg.inv(S)
    vp, vs = christoffel_velocities(C, rho)
    return dict(compliance=S.tolist(), stiffness=C.tolist(), D=dict(zip(("x", "y", "z"), np.diag(C)[:3].tolist())),
                G=dict(zip(("yz", "xz", "xy"), np.diag(C)[3:].tolist())),
                asymmetry=float(np.linalg.norm(C - C.T) / np.linalg.norm(C)),
                V_p=dict(zip(AXES, vp.tolist())),
                V_s={f"{AXES[a]}{AXES[b]}": float(vs[a, b]) for a in range(3) for b in range(3) if a != b})


def anisotropic_moduli(solver, sigma, ctl: StepControl, probe=MODULUS_PROBE, reversal=REVERSAL,
                       sphere_density=QUARTZ_DENSITY_G_CM3, on_step=None):
    """The path of the module docstring at one state σ = (σx, σy, σz)
    (kgf/cm², compression positive).  Returns a History3D whose ``moduli``
    holds ``loading`` and ``elastic`` (each :func:`moduli_of` with the
    probed principal stresses ``stress``), ``density`` and the consolidated
    ``slid_fraction``; None where the consolidation or a probe failed.
    The history's rows: the consolidation, then the reversal step."""
    s = _check_state(sigma)
    p = float(s.mean())
    d = float(probe) * p
    rho = sc_density(sphere_density)
    r = consolidate(solver, s, ctl, on_step=on_step)
    out = dict(state=s.tolist(), density=rho, units=_UNITS, probe=float(probe), reversal=float(reversal),
               slid_fraction=None, loading=None, elastic=None)
    res = r.as_(AnisotropicModuliHistory, moduli_p=p, moduli=out)
    if r.message:
        return res
    out["slid_fraction"] = r.rows[-1]["slid_fraction"] if r.rows else 0.0
    base = principal_fe(s)
    for dl in LOADING_PROBES * float(reversal) * p:
        try:
            S_load = probe_compliance(solver, base, dl, loading_signs(s))
        except NewtonFailure:
            solver.revert()
            continue
        out["loading"] = dict(stress=s.tolist(), probe_size=dl, **moduli_of(S_load, rho))
        break
    dev = s - p
    top = np.abs(dev).max()
    s_rev = s - (float(reversal) * p / top) * dev if top > 1e-12 * p else s
    if top > 1e-12 * p:
        rr = stress_leg(solver, lambda lam: base + lam * (principal_fe(s_rev) - base), 1.0, ctl.fixed(1), 1.0, 0.0,
                        on_step=on_step, label="anisotropic-moduli", tau_of=lambda lam: 1.0 - lam,
                        step0=len(r.rows), observe=observer_3d(solver))
        res.rows += rr.rows
        if rr.message:
            res.message = f"reversal: {rr.message}"
            return res
    try:
        S_el = probe_compliance(solver, principal_fe(s_rev), d)
        out["elastic"] = dict(stress=s_rev.tolist(), probe_size=d, **moduli_of(S_el, rho))
    except NewtonFailure:
        solver.revert()
    return res


# ------------------------------------------------------------------ exponents
def _ols(X, y):
    beta, *_ = np.linalg.lstsq(X, y, rcond=None)
    res = y - X @ beta
    dof = max(len(y) - X.shape[1], 1)
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(X.T @ X)
    return beta, np.sqrt(np.diag(cov)), float(np.sqrt(np.mean(res ** 2)))


def fit_exponents(records):
    """Least-squares power laws of the velocities against the principal
    stresses: log V = log B + n_a log σa + n_b log σb + n_c log σc.

    ``records``: [(stress (3,), V_p (3,), V_s (3, 3) [propagation,
    polarisation])].  V_s: a propagation, b polarisation, c the third axis,
    all six (a, b) of every state pooled (Roesler, Eq. 3; Knox et al., Eq. 4);
    V_p: a propagation, (b, c) the two other axes in both orders (so n_b =
    n_c; Kopperman et al., Eq. 5).  Returns {"V_s": ..., "V_p": ...}, each
    dict(n=[n_a, n_b, n_c], se=[standard errors], B (m/s at 1 kgf/cm²),
    rms (RMS residual of log V), rows).  The pooled rows are not independent
    (V_s(a, b) and V_s(b, a), the two orders of V_p): the standard errors are
    those of ordinary least squares over the rows, a lower bound."""
    out = {}
    for kind in ("V_s", "V_p"):
        X, y = [], []
        for sig, vp, vs in records:
            ls = np.log(np.asarray(sig, dtype=float))
            for a in range(3):
                for b in range(3):
                    if a == b:
                        continue
                    c = 3 - a - b
                    X.append([1.0, ls[a], ls[b], ls[c]])
                    y.append(math.log(vs[a][b] if kind == "V_s" else vp[a]))
        X, y = np.array(X), np.array(y)
        if len(y) < 5:
            raise ValueError(f"records: need at least 2 stress states for a fit of 4 coefficients, got {len(records)}")
        beta, se, rms = _ols(X, y)
        out[kind] = dict(n=beta[1:].tolist(), se=se[1:].tolist(), B=float(math.exp(beta[0])), rms=rms, rows=len(y))
    return out


def velocity_record(entry_moduli, which="elastic"):
    """(stress, V_p (3,), V_s (3, 3)) of one run's ``moduli`` for :func:`fit_exponents`."""
    m = entry_moduli[which]
    vs = np.full((3, 3), np.nan)
    for a in range(3):
        for b in range(3):
            if a != b:
                vs[a, b] = m["V_s"][AXES[a] + AXES[b]]
    return m["stress"], np.array([m["V_p"][c] for c in AXES]), vs


# ------------------------------------------------------------------ the path
def _run(ctx):
    ld = ctx.run.loading
    return anisotropic_moduli(ctx.solver, ld.states[0], ctx.ctl, probe=ld.probe, reversal=ld.reversal,
                              sphere_density=ld.sphere_density, on_step=ctx.on_step)


def _summary(ctx, res, hist):
    return dict(moduli=res.moduli)


def _outcome(ctx, res):
    if res.message:
        return "stopped", res.message
    if res.moduli["elastic"] is None or res.moduli["loading"] is None:
        return "stopped", "a probe did not converge"
    return "ok", None


def _deviation(row):
    """max_k |σ_k − p| of a history row (kgf/cm²): the PVD time."""
    return max(abs(row[f"s{c}"] + row["p"]) for c in ("xx", "yy", "zz"))


register(LoadPath(AnisotropicModuliLoading, _run, summary_fields=("moduli",), summary=_summary,
                  expand=(("states", "st"),), dims=(3,), outcome=_outcome,
                  clock=lambda run: LoadClock(_deviation),
                  doc="small-strain tangent and wave velocities under anisotropic stress (Eqs. 3–5, 22–23)"))
