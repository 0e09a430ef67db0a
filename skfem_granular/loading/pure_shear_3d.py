"""Pure shear of a 3-D box of cubic arrays at constant mean stress with the
intermediate-stress parameter b (the 3-D counterpart of report §8.2; the
array law §5.1, Eqs. 18–21, the contacts' Coulomb limit Eq. 9): the
runners under stress and strain control, the failure record, the summary
fields, the uniform-stress first-slip estimate and the b-sweep figure of
the ``pure-shear`` path on a 3-D medium (its keys and registration:
:mod:`skfem_granular.loading.pure_shear`, which dispatches here on a 3-D
medium).

Conventions (:mod:`skfem_granular.loading.axes3d`; stress kgf/cm²,
compression positive): isotropic consolidation to σ0 (set exactly), then
τ = (σ1 − σ3)/2 raised at constant mean stress p = σ0 with σ1 along d1 (at
α from z in the x–z plane), σ2 along y, σ3 along d3 and b = (σ2 − σ3)/(σ1 −
σ3) held (:func:`~skfem_granular.loading.axes3d.lode_stresses`):

    σ1 = σ0 + 2τ(2 − b)/3,   σ2 = σ0 + 2τ(2b − 1)/3,   σ3 = σ0 − 2τ(1 + b)/3.

b = 1/2 is σ2 = σ0 (at α = 0: σ1 = σ0 + τ along z, σ3 = σ0 − τ along x,
σ2 = σ0 along y); b = 0 is an axisymmetric compression and b = 1 an
axisymmetric extension about the σ1 (σ3) axis, both at constant p.  γ =
ε1 − ε3 of the volume-averaged strain.  The failure's mobilised friction
angle is sin φ = (σ1 − σ3)/(σ1 + σ3), its Lode angle tan θ = (2b − 1)/√3.

Under ``control = "stress"`` τ is prescribed and the failure is the last τ
at which a step converged, the next step cut until half of it is below
``failure_resolution`` × τ (as the triaxial path).  Under ``control =
"strain"`` γ is prescribed (:class:`~skfem_granular.fe.stepping.StrainControl`
with :func:`~skfem_granular.loading.axes3d.gamma_weights_3d`) and τ is an
unknown, through the peak of τ to twice γ at the peak or to ``gamma_max``;
the failure is the peak (:func:`skfem_granular.loading.failure.classify`).

Closed form: a box whose arrays are all rotated 45° about y carries
σ11 = σ33 = (σx + σz)/2, |σ13| = |σz − σx|/2 and σ22 = σy in the array's
axes; at α = 0 contacts 1 and 3 slide together when |σ13| = f σ11 (Eq. 9),
whatever σ2 = σy: sin φ = f for every b, i.e. τ_f = fσ0/(1 − f(1 − 2b)/3)
(:func:`skfem_granular.loading.failure_criteria.mohr_coulomb_tau` at
φ = asin f).  Such a box is a Mohr–Coulomb material in the sector of
α = 0; a random box is compared in the π-plane with Mohr–Coulomb and
Matsuoka–Nakai through its b = 0 failure (:func:`b_sweep`, ``b_sweep.png``).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from skfem_granular.fe.stepping import StepControl, StrainControl, march
from skfem_granular.figures.aggregate import plot_shear_curves
from skfem_granular.figures.pi_plane import plot_b_sweep
from skfem_granular.loading.axes import strain_vector
from skfem_granular.loading.axes3d import gamma_weights_3d, lode_angle, lode_stresses, principal_to_fe_3d
from skfem_granular.loading.failure import classify
from skfem_granular.loading.failure_criteria import (matsuoka_nakai_tau, mohr_coulomb_tau, phi_of, pi_plane,
                                                     pi_plane_curve, principal_stresses)
from skfem_granular.loading.history3d import (History3D, isotropic_stress, observer_3d_axes, shear_modulus_3d,
                                              small_strain_moduli_3d)
from skfem_granular.loading.legs import stress_leg

__all__ = ["B_DEFAULT", "lode_load", "pure_shear_3d", "strain_controlled_pure_shear_3d", "first_slip_prediction_3d",
           "run_3d", "summary_3d", "figures_3d", "b_sweep"]

#: b of a 3-D pure-shear run when the scene gives none: σ2 = σ0.
B_DEFAULT = (0.5,)


def lode_load(sigma0, alpha, b):
    """(s_base, g_fe): the FE stress σ⁰(τ) = s_base + τ g_fe (Voigt, tension
    positive, kgf/cm²) of the path at constant mean stress σ0 with σ1 at α
    (degrees) from z and the intermediate-stress parameter b."""
    return isotropic_stress(sigma0), principal_to_fe_3d(*lode_stresses(0.0, 1.0, b), alpha)


def _moduli(solver, sigma0, alpha):
    """(G_max, K_max) at the isotropic σ0: the shear modulus at the path's
    axes (:func:`~skfem_granular.loading.history3d.shear_modulus_3d`, at
    α = 0 the G_max of the other 3-D paths) and the bulk modulus
    (:func:`~skfem_granular.loading.history3d.small_strain_moduli_3d`)."""
    return shear_modulus_3d(solver, sigma0, alpha), small_strain_moduli_3d(solver, sigma0)[1]


def _failure(sigma0, b, tau, row):
    """The fields of a 3-D pure-shear failure at τ (kgf/cm²)."""
    s1, s2, s3 = lode_stresses(sigma0, tau, b)
    return dict(tau=float(tau), ratio=float(tau) / sigma0, b=float(b), lode_angle=lode_angle(b),
                sigma1=s1, sigma2=s2, sigma3=s3, sin_phi=(s1 - s3) / (s1 + s3), phi=float(phi_of(s1, s3)),
                p=float(sigma0), gamma=row.get("gamma", 0.0), eps_vol=row.get("eps_vol"),
                slid_fraction=row.get("slid_fraction", 0.0), opened=row.get("open_fraction", 0.0))


def pure_shear_3d(solver, sigma0, alpha, b, ctl: StepControl, tau_max=None, to_failure=True, on_step=None):
    """Stress control (module docstring): isotropic σ0, then τ at constant p
    with σ1 at α from z and b held, to failure (or to ``tau_max``).  Returns
    a :class:`~skfem_granular.loading.history3d.History3D` whose ``failure``
    holds τ, τ/σ0, b, the Lode angle (degrees), σ1, σ2, σ3, sin φ and φ
    (degrees) at the last converged step, the bracket of τ and why the next
    step failed; G_max, K_max probed at σ0."""
    sigma0 = float(sigma0)
    s_base, g = lode_load(sigma0, alpha, b)
    solver.set_isotropic(sigma0)
    G, K = _moduli(solver, sigma0, alpha)
    r = stress_leg(solver, lambda t: s_base + t * g, tau_max if tau_max is not None else np.inf, ctl, sigma0,
                   alpha, on_step=on_step, to_failure=to_failure and tau_max is None, label="pure-shear",
                   tau_of=lambda t: t, observe=observer_3d_axes(solver, alpha))
    if r.failure is not None:
        last = r.rows[-1] if r.rows else {}
        r.failure = dict(_failure(sigma0, b, float(r.failure["lam"]), last), control="stress",
                         bracket=r.failure["bracket"], resolution=ctl.failure_resolution,
                         reason=r.failure["reason"])
    return r.as_(History3D, G_max=G, K_max=K, moduli_p=sigma0)


def strain_controlled_pure_shear_3d(solver, sigma0, alpha, b, ctl: StepControl, gamma_max=None, on_step=None,
                                    stop_after_peak=2.0):
    """Strain control (module docstring): γ = ε1 − ε3 from the isotropic σ0
    prescribed, τ an unknown, to ``gamma_max`` or through the peak of τ to
    ``stop_after_peak`` × γ at the peak.  ``failure``: the peak of τ on the
    path (:func:`~skfem_granular.loading.failure.classify`: ``peak_passed``,
    the first local maximum as the stress-control limit) with b, the Lode
    angle, σ1, σ2, σ3, sin φ and φ there."""
    sigma0 = float(sigma0)
    s_base, g = lode_load(sigma0, alpha, b)
    solver.set_isotropic(sigma0)
    G, K = _moduli(solver, sigma0, alpha)
    c = strain_vector(solver, gamma_weights_3d(alpha))
    control = StrainControl(solver, s_base, g, c, sigma0 / (G if G else 1e3 * sigma0), tau_of=lambda lam: lam,
                            gamma_end=gamma_max, stop_after_peak=stop_after_peak, eig_every=0, label="pure-shear",
                            origin=float(c @ solver.u))
    r = march(control, ctl, observer_3d_axes(solver, alpha), on_step=on_step, label="pure-shear")
    fail = classify(r.stability, r.rows, sigma0)
    if fail is not None:
        k = int(np.argmax([row["tau"] for row in r.rows]))
        fail = dict(fail, **{k_: v for k_, v in _failure(sigma0, b, fail["tau"], r.rows[k]).items()
                             if k_ not in fail}, control="strain",
                    reason=r.message or ("path followed past the peak of τ" if fail["peak_passed"]
                                         else "path followed to its end"))
    r.failure = fail
    return r.as_(History3D, G_max=G, K_max=K, moduli_p=sigma0)


def first_slip_prediction_3d(rotations, alpha, b, f):
    """Uniform-stress estimate of the first slip, τ/σ0: every array carries
    the applied stress σ0 I + τ G (G = the FE load direction of
    :func:`lode_load`, compression positive), in its axes σ' = Q σ Qᵀ (rows
    of Q: the array's axes); contact i slides (Eq. 9) when the shear on its
    face reaches f times the normal stress, √(σ'ij² + σ'ik²) = f σ'ii, at
    τ/σ0 = f/(h_i − f G'ii) with h_i = √(G'ij² + G'ik²), when that is
    positive; the minimum over contacts and arrays (None if no contact ever
    slides under the uniform stress)."""
    Q = np.asarray(rotations, dtype=float)
    Gv = -principal_to_fe_3d(*lode_stresses(0.0, 1.0, b), alpha)
    Gt = np.array([[Gv[0], Gv[5], Gv[4]], [Gv[5], Gv[1], Gv[3]], [Gv[4], Gv[3], Gv[2]]])
    Gp = np.einsum("eij,jk,elk->eil", Q, Gt, Q)                # (n_el, 3, 3) in the arrays' axes
    diag = np.einsum("eii->ei", Gp)
    h = np.sqrt(np.maximum((Gp ** 2).sum(axis=2) - diag ** 2, 0.0))
    den = h - f * diag
    with np.errstate(divide="ignore"):
        r = np.where(den > 1e-12 * (np.abs(h) + 1.0), f / np.where(den > 0, den, 1.0), np.inf)
    m = float(r.min())
    return m if math.isfinite(m) else None


def _b_of(run):
    return float((run.loading.b or B_DEFAULT)[0])


def run_3d(ctx):
    """The runner of the pure-shear path on a 3-D medium."""
    r, ld = ctx.run, ctx.run.loading
    b = _b_of(r)
    if ld.control == "strain":
        return strain_controlled_pure_shear_3d(ctx.solver, r.sigma0, r.alpha, b, ctx.ctl, gamma_max=ld.gamma_max,
                                               on_step=ctx.on_step)
    if ld.control != "stress":
        raise ValueError(f"loading.control {ld.control!r} does not run on a 3-D medium (allowed: 'stress' | "
                         "'strain')")
    if ld.to_failure:
        return pure_shear_3d(ctx.solver, r.sigma0, r.alpha, b, ctx.ctl, on_step=ctx.on_step)
    return pure_shear_3d(ctx.solver, r.sigma0, r.alpha, b, ctx.ctl, tau_max=max(ld.targets) * r.sigma0,
                         to_failure=False, on_step=ctx.on_step)


def summary_3d(ctx, res, hist):
    """The pure-shear summary fields of a 3-D run: G_max (the 3-D probe),
    the τ/σ0 at which an element first slid and its uniform-stress
    estimate (:func:`first_slip_prediction_3d`)."""
    r = ctx.run
    out = dict(G_max=res.G_max, first_slip_tau_ratio=None, first_slip_uniform_prediction=None)
    if res.rows:
        slid = hist["slid_fraction"] > 0
        out["first_slip_tau_ratio"] = float(hist["tau"][slid][0] / r.sigma0) if np.any(slid) else None
        out["first_slip_uniform_prediction"] = first_slip_prediction_3d(ctx.mesh.rotations, r.alpha, _b_of(r),
                                                                        r.material.friction)
    return out


def b_sweep(entries):
    """The failures of 3-D pure-shear runs for the b-sweep: a list of groups,
    one per (σ0, α), each a dict with ``sigma0``, ``alpha``, and arrays
    ``b``, ``ratio`` (τ_f/σ0), ``phi`` (degrees), ``sigma`` ((3, n): σ1, σ2,
    σ3 at failure), sorted by b; with a b = 0 run, ``phi_tc`` (its φ) and
    the Mohr–Coulomb and Matsuoka–Nakai ``mc_ratio``, ``mn_ratio``,
    ``mn_phi`` at the group's b (else None)."""
    groups = {}
    for e in entries:
        f = e.get("failure")
        if not f or f.get("b") is None:
            continue
        par = e["parameters"]
        groups.setdefault((par["sigma0"], par["alpha"]), []).append(f)
    out = []
    for (s0, a), fs in groups.items():
        fs = sorted(fs, key=lambda f: f["b"])
        b = np.array([f["b"] for f in fs])
        g = dict(sigma0=s0, alpha=a, b=b, ratio=np.array([f["ratio"] for f in fs]),
                 phi=np.array([f["phi"] for f in fs]),
                 sigma=np.array([[f["sigma1"], f["sigma2"], f["sigma3"]] for f in fs]).T,
                 phi_tc=None, mc_ratio=None, mn_ratio=None, mn_phi=None)
        if b[0] == 0.0 and 0.0 < g["phi"][0] < 90.0:
            phi_tc = float(g["phi"][0])
            mn = matsuoka_nakai_tau(phi_tc, b)
            s = principal_stresses(1.0, mn, b)
            g.update(phi_tc=phi_tc, mc_ratio=mohr_coulomb_tau(phi_tc, b), mn_ratio=mn, mn_phi=phi_of(s[0], s[2]))
        out.append(g)
    return out


def figures_3d(out, entries, hists):
    """shear_curves.png: (σ1 − σ3) against γ = ε1 − ε3 of every run, failure
    marked; b_sweep.png (when a (σ0, α) has runs at two or more b): φ
    against b and the failure points in the π-plane (τ/σ0 scale) with the
    Mohr–Coulomb hexagon and the Matsuoka–Nakai curve through the b = 0
    failure (:func:`b_sweep`)."""
    out = Path(out)
    curves = []
    for e in entries:
        h = hists[e["label"]]
        fail = e.get("failure")
        curves.append(dict(label=e["label"], gamma=h["gamma"], q=h["sigma1"] - h["sigma3"],
                           failure=None if not fail else {"gamma": fail["gamma"], "tau": fail["tau"]}))
    p1 = out / "shear_curves.png"
    plot_shear_curves(p1, curves, title="3-D pure shear at constant mean stress", xlabel="γ = ε1 − ε3",
                      ylabel="σ1 − σ3 (kgf/cm²)")
    paths = [str(p1)]
    groups = [g for g in b_sweep(entries) if g["b"].size >= 2]
    if groups:
        bb = np.linspace(0.0, 1.0, 101)
        series = []
        for g in groups:
            x, y = pi_plane(*(g["sigma"] / g["sigma0"]))
            ref = None
            if g["phi_tc"] is not None:
                mn = matsuoka_nakai_tau(g["phi_tc"], bb)
                s = principal_stresses(1.0, mn, bb)
                ref = dict(phi_tc=g["phi_tc"], b=bb, mn_phi=phi_of(s[0], s[2]),
                           mc_pi=pi_plane_curve(lambda b_, phi=g["phi_tc"]: mohr_coulomb_tau(phi, b_)),
                           mn_pi=pi_plane_curve(lambda b_, phi=g["phi_tc"]: matsuoka_nakai_tau(phi, b_)))
            series.append(dict(label=f"σ0 = {g['sigma0']:g}, α = {g['alpha']:g}°", b=g["b"], phi=g["phi"],
                               pi=(x, y), reference=ref))
        p2 = out / "b_sweep.png"
        plot_b_sweep(p2, series, title="3-D pure shear: failure against b (constant p)")
        paths.append(str(p2))
    return paths
