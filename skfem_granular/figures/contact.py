"""The six verification paths of the report's §4.1.2 (Figs. 17–22), drawn for
both contact laws beside the Mindlin / Masing closed forms.

:func:`verification_figure` writes a PNG (2×3 panels of T against δ) and
returns the largest deviations.  Units: kgf and cm (δ plotted in 1e-4 cm).

Closed forms used (constant N):

* Mindlin (Eq. B1): δ = 3(2−ν)fN/(8Ga)·[1 − (1 − T/(fN))^{2/3}];
* Masing: unloading from T*: δ = δM(T*) − 2δM((T* − T)/2); reloading from
  −T*: δ = −δM(T*) + 2δM((T* + T)/2).

The report's constant-N comparison curves of cases 3 and 5 ("T from 0 to 1.0
kgf at N = 1.61 kgf") pass the Coulomb limit fN = 0.805 kgf; we draw the
constant-N curves at N = 1.61 kgf (T to 0.8 kgf) and N = 2.01 kgf (T to
1.0 kgf) instead.
"""
from __future__ import annotations

import math
import time

import numpy as np

from skfem_granular.materials import QUARTZ_1964
from skfem_granular.contact import closed_forms
from skfem_granular.contact.drives import follow_force_path
from skfem_granular.contact import law_registry
from skfem_granular.figures.canvas import new_figure, save

#: The two laws the figure draws (registered names; the figure compares them).
DRAWN = ("yield-cone", "mdr")

#: Default options: springs (of the laws that take them), substeps per
#: plotted segment, the largest tangential (or f × normal) force change per
#: plotted segment (kgf).
DEFAULTS = {"springs": 1000, "substeps": 2, "segment": 0.05}

_SCALE = 1e4  # δ plotted in 1e-4 cm


def mindlin_delta(T, N, material=QUARTZ_1964, radius=1.0):
    """Mindlin's Eq. B1, signed, at constant N (cm):
    :func:`closed_forms.mindlin_loading` with this module's defaults."""
    return closed_forms.mindlin_loading(T, N, material, radius)


def _densify(vertices, seg, f):
    """Points along straight legs between the (N, T) vertices; returns N, T and
    the index of each vertex in the dense path."""
    Ns, Ts, idx = [vertices[0][0]], [vertices[0][1]], [0]
    for (N0, T0), (N1, T1) in zip(vertices[:-1], vertices[1:]):
        k = max(4, int(math.ceil(max(abs(T1 - T0), f * abs(N1 - N0)) / seg - 1e-9)))
        w = np.arange(1, k + 1) / k
        Ns.extend(N0 + w * (N1 - N0))
        Ts.extend(T0 + w * (T1 - T0))
        idx.append(len(Ns) - 1)
    return np.array(Ns), np.array(Ts), idx


def _cases():
    """The six force paths as (N, T) vertices (kgf), with their constant-N
    reference curves [(N, Tmax)] and whether the path itself has a closed form."""
    osc = [(1.61 + t / 0.3, t) for t in (0.0, 0.3, -0.3, 0.3, -0.3, 0.3, -0.3, 0.3)]
    return [
        dict(key="1", title="1: N = 1.61, T = ±0.8 (dT/dN > f)",
             vertices=[(1.61, 0.0), (1.61, 0.8), (1.61, -0.8), (1.61, 0.8)], refs=[], closed=True),
        dict(key="2", title="2: oblique, dT/dN = 0.3 < f, T = ±0.3",
             vertices=[(1.61, 0.0)] + osc[1:], refs=[(1.61, 0.8)], closed=False),
        dict(key="3", title="3: N 1.61→2.01, T 0.4→0.6, →1.0",
             vertices=[(1.61, 0.0), (1.61, 0.4), (2.01, 0.6), (2.01, 1.0)],
             refs=[(1.61, 0.8), (2.01, 1.0)], closed=False),
        dict(key="4", title="4: N 2.01→1.61, T 0.5→0.3, →0.8",
             vertices=[(2.01, 0.0), (2.01, 0.5), (1.61, 0.3), (1.61, 0.8)],
             refs=[(1.61, 0.8), (2.01, 1.0)], closed=False),
        dict(key="5", title="5: N 1.61→2.01, T 0.4→0.2",
             vertices=[(1.61, 0.0), (1.61, 0.4), (2.01, 0.2)],
             refs=[(1.61, 0.8), (2.01, 1.0)], closed=False),
        dict(key="6", title="6: (2.01,0)→(2.01,.6)→(1.61,.4)→(1.81,.2)→(1.61,0)",
             vertices=[(2.01, 0.0), (2.01, 0.6), (1.61, 0.4), (1.81, 0.2), (1.61, 0.0)],
             refs=[(1.61, 0.8), (2.01, 1.0)], closed=False),
    ]


def _closed_form_case1(T, idx, N, material, radius):
    """Mindlin loading to T*, Masing unloading to −T*, Masing reloading to T*."""
    Ts = T[idx[1]]
    d = np.empty_like(T)
    dM = lambda t: mindlin_delta(t, N, material, radius)
    i1, i2 = idx[1], idx[2]
    d[: i1 + 1] = dM(T[: i1 + 1])
    d[i1 + 1: i2 + 1] = dM(Ts) - 2.0 * dM((Ts - T[i1 + 1: i2 + 1]) / 2.0)
    d[i2 + 1:] = -dM(Ts) + 2.0 * dM((Ts + T[i2 + 1:]) / 2.0)
    return d


def _split_options(law_options):
    """Options per drawn law: a key of law_options (or of DEFAULTS) goes to
    every drawn law whose constructor takes it (an error if none does), a
    key naming a drawn law holds a dict for that law only."""
    opts = dict(DEFAULTS)
    per = {name: {} for name in DRAWN}
    # yield-cone is cheap: 20 substeps per segment keep its first-order error
    # on legs with N falling during slip (cases 2 and 6) near 1e-3, unless the
    # caller sets substeps
    if "substeps" not in (law_options or {}):
        per["yield-cone"]["substeps"] = 20
    for k, v in (law_options or {}).items():
        if k in DRAWN:
            if not isinstance(v, dict):
                raise ValueError(f"law_options[{k!r}] must be a dict of options for that law")
            per[k].update(v)
        else:
            opts[k] = v
    seg = opts.pop("segment")
    if not (isinstance(seg, (int, float)) and seg > 0):
        raise ValueError(f"segment must be a positive force (kgf), got {seg!r}")
    takes = {name: law_registry.law_class(name).option_names() for name in DRAWN}
    for k in opts:
        if not any(k in t for t in takes.values()):
            raise ValueError(f"bad option {k!r}: no drawn law takes it ({', '.join(DRAWN)})")
    law_opts = {}
    for name in DRAWN:
        o = {k: v for k, v in opts.items() if k in takes[name]}
        o.update(per[name])
        law_opts[name] = o
    return law_opts, float(seg)


def _run(law, N, T, opts, material, radius):
    r = follow_force_path(N, T, law=law, material=material, radius=radius, **opts)
    return np.asarray(r.tangential, dtype=float), r.wall_time_s


def _dev(a, b, scale):
    return float(np.max(np.abs(a - b)) / scale)


def verification_figure(outpath, law_options=None, material=QUARTZ_1964, radius=1.0):
    """Draw the six §4.1.2 verification paths for both laws; write a PNG.

    Parameters
    ----------
    outpath : file name of the PNG.
    law_options : dict, optional.  ``springs`` (mdr, default 1000),
        ``substeps`` (per plotted segment, default 2), ``segment`` (largest
        force change per plotted segment, kgf, default 0.05); any other key is
        passed to every drawn law that takes it, and a key ``"yield-cone"`` or
        ``"mdr"`` holding a dict passes options to that law only.

    Returns
    -------
    dict: ``cases`` maps "1".."6" to a dict with ``yield-cone_vs_closed``,
    ``mdr_vs_closed`` (largest |δ − δ_closed| / max|δ_closed| on the path of
    case 1, and on the constant-N reference curves of the other cases; None
    where there is none), ``yield-cone_vs_mdr`` (relative to max|δ| of the
    path), ``max_delta_cm``; case 2 also ``loop_first_cycle`` and
    ``loop_last_cycle`` (largest gap between the down and up branches of a
    cycle relative to max|δ|).  Also ``outpath``, ``wall_time_s``, ``options``.
    """
    t0 = time.perf_counter()
    law_opts, seg = _split_options(law_options)
    f = material.friction
    fig, axes = new_figure(2, 3, size=(15, 9))
    out = {}
    ref_cache = {}

    def reference(Nc, Tmax):
        key = (Nc, Tmax)
        if key not in ref_cache:
            Nr, Tr, _ = _densify([(Nc, 0.0), (Nc, Tmax)], seg, f)
            dc = mindlin_delta(Tr, Nc, material, radius)
            devs = {}
            for law in DRAWN:
                d, _ = _run(law, Nr, Tr, law_opts[law], material, radius)
                devs[law] = _dev(d, dc, np.max(np.abs(dc)))
            ref_cache[key] = (Tr, dc, devs)
        return ref_cache[key]

    for ax, case in zip(axes.ravel(), _cases()):
        N, T, idx = _densify(case["vertices"], seg, f)
        dy, _ = _run("yield-cone", N, T, law_opts["yield-cone"], material, radius)
        dm, _ = _run("mdr", N, T, law_opts["mdr"], material, radius)
        scale = max(np.max(np.abs(dy)), 1e-300)
        res = {"max_delta_cm": float(scale), "yield-cone_vs_mdr": _dev(dy, dm, scale),
               "yield-cone_vs_closed": None, "mdr_vs_closed": None}
        if case["closed"]:
            dc = _closed_form_case1(T, idx, case["vertices"][0][0], material, radius)
            cs = np.max(np.abs(dc))
            res["yield-cone_vs_closed"] = _dev(dy, dc, cs)
            res["mdr_vs_closed"] = _dev(dm, dc, cs)
            ax.plot(dc * _SCALE, T, color="k", lw=3.5, alpha=0.25, label="Mindlin/Masing (closed form)")
        for j, (Nc, Tmax) in enumerate(case["refs"]):
            Tr, dc, devs = reference(Nc, Tmax)
            for law in DRAWN:
                prev = res[f"{law}_vs_closed"]
                res[f"{law}_vs_closed"] = max(devs[law], prev or 0.0)
            ax.plot(dc * _SCALE, Tr, "--", color="0.45", lw=1.2,
                    label=f"Mindlin, N = {Nc:g} kgf" if j == 0 else f"N = {Nc:g} kgf")
            ax.annotate(f"N={Nc:g}", (dc[-1] * _SCALE, Tr[-1]), fontsize=7, color="0.35",
                        xytext=(2, -8), textcoords="offset points")
        if case["key"] == "2":
            # cycles: legs 1..7 alternate down (odd→even vertex) and up
            def gap(i_down_start):
                a, b, c = idx[i_down_start], idx[i_down_start + 1], idx[i_down_start + 2]
                down = dy[a:b + 1][::-1]   # from −0.3 to +0.3 in T
                up = dy[b:c + 1]
                n = min(len(down), len(up))
                return float(np.max(np.abs(down[:n] - up[:n])) / scale)
            res["loop_first_cycle"] = gap(1)
            res["loop_last_cycle"] = gap(len(idx) - 3)
        ax.plot(dy * _SCALE, T, "-", color="C0", lw=1.5, label="yield-cone")
        step = max(1, len(T) // 40)
        ax.plot(dm[::step] * _SCALE, T[::step], "o", ms=3.5, mfc="none", color="C3", label="mdr")
        ax.set_title(case["title"], fontsize=10)
        ax.set_xlabel("tangential displacement δ (1e-4 cm)")
        ax.set_ylabel("tangential force T (kgf)")
        ax.grid(alpha=0.3)
        ax.axhline(0, color="0.8", lw=0.6)
        ax.axvline(0, color="0.8", lw=0.6)
        # inset: the force path in (N, T)
        ins = ax.inset_axes([0.70, 0.06, 0.28, 0.28])
        ins.plot(N, T, color="C2", lw=1)
        ins.plot(N[0], T[0], "o", color="C2", ms=2)
        ins.set_xlabel("N (kgf)", fontsize=6, labelpad=0)
        ins.set_ylabel("T (kgf)", fontsize=6, labelpad=0)
        ins.tick_params(labelsize=5, pad=1)
        ax.legend(fontsize=7, loc="upper left")
        out[case["key"]] = res
    mo = law_opts["mdr"]
    fig.suptitle("Two quartz spheres (R = %g cm, E = %.0f kgf/cm², ν = %g, f = %g): §4.1.2 verification "
                 "paths; mdr %d springs, %s substeps per segment (yield-cone 20)"
                 % (radius, material.E, material.nu, f, mo["springs"], mo.get("substeps", "default")),
                 fontsize=11)
    save(fig, outpath)
    return {"cases": out, "outpath": str(outpath), "wall_time_s": time.perf_counter() - t0,
            "options": law_opts}
