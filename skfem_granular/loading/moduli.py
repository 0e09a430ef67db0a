"""Constrained moduli D11, D22 at stress ratios K = σ1/σ2 (report §9.3, Fig. 70):
keys, runner (biaxial loading to each K, then stress probes), the
uniform-stress elastic estimate beside them, summary, figures, PVD clock.
Stress and moduli kgf/cm², compression positive."""
from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from skfem_granular.fe import voigt
from skfem_granular.fe.stepping import StepControl
from skfem_granular.figures.aggregate import panels
from skfem_granular.figures.canvas import label, save
from skfem_granular.io.vtk import LoadClock, tau_of_row
from skfem_granular.loading.axes import directions, principal_strains, principal_to_fe
from skfem_granular.loading.history import ModuliHistory
from skfem_granular.loading.legs import straight_leg
from skfem_granular.loading.registry import Alpha, Control, LoadPath, Sigma0, register, stress_only
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.packings.regular_arrays import sc_moduli
from skfem_granular.key_types import Stepping, choice, real, values

__all__ = ["ModuliLoading", "moduli", "uniform_stress_moduli", "PROBE_SIGNS"]

#: Probes of :func:`moduli`: the signs of the trial increments (Δσ1, Δσ2),
#: compression positive.  "load" raises the deviator σ1 − σ2 (+Δσ1, −Δσ2),
#: "unload" lowers it (−Δσ1, +Δσ2), "central" takes both.
PROBE_SIGNS = {"central": ((1, -1), (1, -1)), "load": ((1,), (-1,)), "unload": ((-1,), (1,))}


class ModuliLoading(Stepping):
    """Constrained moduli D11, D22 at stress ratios K = σ1/σ2 (§9.3, Fig. 70)."""
    path: Literal["moduli"] = "moduli"
    sigma0: Sigma0 = Field(description="σ2, held, kgf/cm²")
    ratios: values(real(ge=1.0, unit="K = σ1/σ2")) = Field(description="stress ratios K = σ1/σ2, "
                                                                      "visited in increasing order")
    probe: real(gt=0.0, le=0.2, unit="Δσ/σ2") = Field(0.01, description="probe increment Δσ relative to σ2")
    probe_sign: choice("central", "load", "unload") = Field(
        "central", description="'central': ±Δσ central differences; 'load': the one-sided probe raising "
                               "σ1 − σ2 (+Δσ1, −Δσ2); 'unload': the one lowering it (−Δσ1, +Δσ2: every "
                               "contact reverses, elastic)")
    alpha: Alpha = Field([0.0], description="angle of σ1 from the vertical, degrees (left out of the run "
                                            "label at its default)")
    control: Control = Field("stress", description="must be 'stress' (stress probes)")

    @model_validator(mode="after")
    def _control(self):
        return stress_only(self, "moduli")


def moduli(solver, sigma0, ratios, probe, ctl: StepControl, alpha=0.0, on_step=None, probe_sign="central"):
    """Constrained moduli at stress ratios K = σ1/σ2, σ2 = σ0 held: biaxial
    loading to each K in turn, then trial increments of σ1 alone and of σ2
    alone (Δ = probe·σ2, each from the same committed state and reverted)
    give D11 = Δσ1/Δε1 and D22 = Δσ2/Δε2 (kgf/cm²).

    ``probe_sign`` (the sign refers to the deviator σ1 − σ2 the probe
    changes): "central" — +Δ and −Δ, central differences, mixing a loading
    response (contacts keep slipping) with an unloading one; "load" — the
    one-sided probe that raises σ1 − σ2 (+Δσ1 for D11, −Δσ2 for D22),
    against the committed state; "unload" — the one that lowers it (−Δσ1,
    +Δσ2): every contact reverses and the response is elastic (Mindlin's
    initial tangential stiffness), comparable with
    :func:`uniform_stress_moduli`."""
    if probe_sign not in PROBE_SIGNS:
        raise ValueError(f"probe_sign must be one of {', '.join(map(repr, PROBE_SIGNS))}, got {probe_sign!r}")
    signs = PROBE_SIGNS[probe_sign]
    solver.set_isotropic(sigma0)
    out = ModuliHistory("moduli", probe_sign=probe_sign)
    res = []
    s1 = sigma0
    d = probe * sigma0
    for K in sorted(ratios):
        tgt = K * sigma0
        if tgt > s1:
            r = straight_leg(solver, principal_to_fe(s1, sigma0, alpha), principal_to_fe(tgt, sigma0, alpha), ctl,
                             alpha, on_step=on_step, tau_from=0.5 * (s1 - sigma0), tau_to=0.5 * (tgt - sigma0),
                             step0=len(out.rows))
            out.add(r)
            if r.message:
                out.message = f"K = {K}: {r.message}"
                break
            s1 = tgt
        e = {}
        for comp, comp_signs in zip(("1", "2"), signs):
            for sg in comp_signs:
                ds1, ds2 = (sg * d, 0.0) if comp == "1" else (0.0, sg * d)
                solver.solve_step(principal_to_fe(s1 + ds1, sigma0 + ds2, alpha))
                e[comp + ("+" if sg > 0 else "-")] = principal_strains(solver.mean_strain("trial"), alpha)
                solver.revert()
        if probe_sign == "central":
            D11 = 2 * d / (e["1+"][0] - e["1-"][0])
            D22 = 2 * d / (e["2+"][1] - e["2-"][1])
        else:
            e0 = principal_strains(solver.mean_strain(), alpha)
            g1, g2 = signs[0][0], signs[1][0]
            D11 = g1 * d / (e["1" + ("+" if g1 > 0 else "-")][0] - e0[0])
            D22 = g2 * d / (e["2" + ("+" if g2 > 0 else "-")][1] - e0[1])
        res.append(dict(K=K, sigma1=s1, sigma2=sigma0, D11=float(D11), D22=float(D22)))
    if res:
        base = [x for x in res if abs(x["K"] - 1.0) < 1e-12]
        b = base[0] if base else res[0]
        for x in res:
            x["D11_ratio"] = x["D11"] / b["D11"]
            x["D22_ratio"] = x["D22"] / b["D22"]
    out.moduli = res
    return out


def uniform_stress_moduli(beta, sigma0, ratios, alpha=0.0, material=None):
    """Elastic constrained moduli of a medium under uniform stress (the Reuss
    estimate), for comparison with the unloading probe of :func:`moduli`.

    Every element carries the applied stress σ1 = Kσ0 (at α from the
    vertical), σ2 = σ0, resolved in its axes; its elastic compliance is that
    of the sc array at those stresses
    (:func:`skfem_granular.packings.regular_arrays.sc_moduli`: Hertz normal
    stiffness, Mindlin's initial tangential stiffness in series, report
    Eqs. 19–21); the element compliances (global axes) are averaged over the
    elements, and D11 = 1/S_11,11, D22 = 1/S_22,22 in the principal axes
    (kgf/cm²).  Returns (D11, D22), arrays over ``ratios``."""
    material = QUARTZ_1964 if material is None else material
    d1, d2 = directions(alpha)
    u1 = np.array([d1[0] ** 2, d1[1] ** 2, d1[0] * d1[1]])   # unit σ1: (σxx, σyy, σxy)
    u2 = np.array([d2[0] ** 2, d2[1] ** 2, d2[0] * d2[1]])
    out1, out2 = [], []
    for K in ratios:
        S = -principal_to_fe(K * sigma0, sigma0, alpha)          # compression positive
        C = np.zeros((3, 3))
        for T in voigt.stress_transform(voigt.rotation_2d(np.asarray(beta, dtype=float).ravel())):
            # T: (σxx, σyy, σxy) → element axes
            s11, s22, _ = T @ S
            D, Gm = sc_moduli(np.array([s11, s22, s22]), material)
            C += T.T @ np.diag([1.0 / D[0], 1.0 / D[1], 1.0 / Gm[0, 1]]) @ T   # → (εxx, εyy, γxy)
        C /= np.size(beta)
        strain_along = lambda d, e: d[0] ** 2 * e[0] + d[1] ** 2 * e[1] + d[0] * d[1] * e[2]
        out1.append(1.0 / strain_along(d1, C @ u1))
        out2.append(1.0 / strain_along(d2, C @ u2))
    return np.array(out1), np.array(out2)


def _run(ctx):
    r, ld = ctx.run, ctx.run.loading
    return moduli(ctx.solver, r.sigma0, ld.ratios, ld.probe, ctx.ctl, alpha=r.alpha, on_step=ctx.on_step,
                  probe_sign=ld.probe_sign)


def _summary(ctx, res, hist):
    """The moduli per K, each with the uniform-stress elastic estimate of
    its ratio to K = 1 (what the unloading probe should give)."""
    m = [dict(x) for x in res.moduli]
    if m:
        K = [1.0] + [x["K"] for x in m]
        D11, D22 = uniform_stress_moduli(ctx.mesh.beta, ctx.run.sigma0, K, ctx.run.alpha, ctx.run.material)
        for x, a, b in zip(m, D11[1:] / D11[0], D22[1:] / D22[0]):
            x["D11_ratio_uniform_stress"] = float(a)
            x["D22_ratio_uniform_stress"] = float(b)
    return dict(moduli=m)


def _figures(out, entries, hists):
    fig, (a,) = panels(1)
    for e in entries:
        m = e.get("moduli") or []
        K = [x["K"] for x in m]
        sign = e["parameters"]["loading"].get("probe_sign", "central")
        a.plot(K, [x["D11_ratio"] for x in m], "o-", label=f"D11/D11(1) {e['label']} ({sign} probe)")
        a.plot(K, [x["D22_ratio"] for x in m], "s--", label=f"D22/D22(1) {e['label']} ({sign} probe)")
    if entries and entries[0].get("moduli"):
        m = entries[0]["moduli"]
        K = np.array([x["K"] for x in m])
        if "D11_ratio_uniform_stress" in m[0]:
            a.plot(K, [x["D11_ratio_uniform_stress"] for x in m], "^:", color="C3", mfc="none",
                   label="D11 ratio, uniform-stress elastic estimate")
            a.plot(K, [x["D22_ratio_uniform_stress"] for x in m], "v:", color="C4", mfc="none",
                   label="D22 ratio, uniform-stress elastic estimate")
        a.plot(K, K ** (1 / 3), ":", color="k", label="K^(1/3) (sc array)")
        a.plot(K, K ** 0.44, "-.", color="0.5", label="K^0.44 (V_p ∝ σ_a^0.22, Kopperman et al. 1982)")
    label(a, "K = σ1/σ2 (σ2 held)", "constrained modulus ratio", title="constrained moduli (like Fig. 70)", legend=7)
    p = save(fig, Path(out) / "moduli.png")
    return [str(p)]


register(LoadPath(ModuliLoading, _run, summary_fields=("moduli",), summary=_summary, figures=_figures,
                  omit_default=("alpha",), clock=lambda run: LoadClock(tau_of_row, run.sigma0),
                  doc="constrained moduli (§9.3)"))
