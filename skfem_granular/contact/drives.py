"""Follow a force path or a displacement path with a contact law.

A path is a sequence of m points.  It begins by normal loading alone from zero
to the first point's normal component (set exactly: Hertz, no tangential
history), then goes in straight legs from point to point.  Each leg is split
into substeps by the law (``substeps`` per leg, or as many as a maximum force /
displacement increment per substep requires).

Units: kgf and cm.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from skfem_granular.materials import QUARTZ_1964, check_radius
from skfem_granular.contact import hertz
from skfem_granular.contact.law import check_substeps
from skfem_granular.contact.law_registry import make_law, LAWS  # noqa: F401  (LAWS: re-exported)


@dataclass
class PathResult:
    """Result of following a path.

    normal : (m,) approach α of the centres at each point (cm)
    tangential : (m,) or (m, 2) relative tangential displacement δ (cm)
    N : (m,) normal force (kgf);  T : (m,) or (m, 2) tangential force (kgf)
    slip : (m,) gross slip flags;  law : the law used;  state : final state
    """

    normal: np.ndarray
    tangential: np.ndarray
    N: np.ndarray
    T: np.ndarray
    slip: np.ndarray
    law: object
    state: object = field(repr=False)
    wall_time_s: float = 0.0

    @property
    def alpha(self):
        return self.normal

    @property
    def delta(self):
        return self.tangential


def _check_path(name, a, m=None):
    a = np.asarray(a, dtype=float)
    if a.ndim == 0:
        a = a[None]
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite")
    return a


def _tangential(name, T, m):
    T = _check_path(name, T)
    one_d = T.ndim == 1
    if one_d:
        T2 = np.stack([T, np.zeros_like(T)], axis=-1)
    elif T.ndim == 2 and T.shape[1] == 2:
        T2 = T
    else:
        raise ValueError(f"{name} must have shape (m,) or (m, 2), got {T.shape}")
    if T2.shape[0] != m:
        raise ValueError(f"{name} has {T2.shape[0]} points but the normal path has {m}")
    return T2, one_d


def _start(lw, N0, N_max):
    """The law sized for the path's largest normal force N_max and one
    contact under N0 alone."""
    lw = lw.sized_for(max(N_max, 1e-300))
    return lw, lw.initial_state(1, N0)


def _law(law, material, radius, substeps, options):
    """The law of a drive: made by name (with ``substeps``, checked by the
    law) or given; a given law's substeps are overridden per leg, checked by
    the law's own check."""
    if isinstance(law, str):
        if substeps is not None:
            options = dict(options, substeps=substeps)
        return make_law(law, material, radius, **options)
    if substeps is not None:
        check_substeps(substeps)
    return law


def _n_sub(law, dist, step, substeps):
    if step is None:
        return substeps if substeps is not None else law.substeps
    return max(1, int(math.ceil(dist / step - 1e-12)))


def follow_force_path(N, T, *, law="yield-cone", material=QUARTZ_1964, radius=1.0,
                      substeps=None, force_step=None, **law_options):
    """Displacements along a force path (the report's program CONTACT).

    Parameters
    ----------
    N : (m,) normal forces (kgf), ≥ 0.
    T : (m,) or (m, 2) tangential forces (kgf), |T| ≤ f N.
    law : a registered law name ("yield-cone", "mdr"; :mod:`.law_registry`) or a
        law;  material, radius (cm): the spheres.
    substeps : substeps per leg (default: the law's, 20).
    force_step : alternatively, the largest force increment (kgf) per substep.
    law_options : passed to the law (e.g. ``springs`` for mdr).

    Returns a :class:`PathResult` with ``.normal`` (α, cm) and ``.tangential``
    (δ, cm) at every point.
    """
    import time
    t0 = time.perf_counter()
    check_radius(radius)
    N = _check_path("N", N)
    if N.ndim != 1:
        raise ValueError(f"N must have shape (m,), got {N.shape}")
    m = N.shape[0]
    T2, one_d = _tangential("T", T, m)
    if np.any(N < 0):
        raise ValueError("N must be >= 0 at every point (kgf, compression positive)")
    if force_step is not None and not (float(force_step) > 0):
        raise ValueError(f"force_step must be > 0 (kgf), got {force_step!r}")
    lw = _law(law, material, radius, substeps, law_options)
    lw, s = _start(lw, N[0], float(np.max(N)))
    out_a = np.zeros(m)
    out_d = np.zeros((m, 2))
    out_T = np.zeros((m, 2))
    slip = np.zeros(m, dtype=bool)
    prevN, prevT = float(N[0]), np.zeros(2)
    for i in range(m):
        dist = math.hypot(N[i] - prevN, float(np.linalg.norm(T2[i] - prevT)))
        if i == 0 and dist == 0.0:
            pass
        else:
            k = _n_sub(lw, dist, force_step, substeps)
            s = lw.force_step(s, np.array([N[i]]), T2[i][None, :], substeps=k)
        out_a[i] = np.real(s.alpha[0])
        out_d[i] = np.real(s.delta[0])
        out_T[i] = np.real(s.T[0])
        slip[i] = bool(s.slip[0])
        prevN, prevT = float(N[i]), T2[i]
    tang = out_d[:, 0] if one_d else out_d
    TT = out_T[:, 0] if one_d else out_T
    return PathResult(out_a, tang, np.array(N, dtype=float), TT, slip, lw, s, time.perf_counter() - t0)


def follow_displacement_path(alpha, delta, *, law="yield-cone", material=QUARTZ_1964, radius=1.0,
                             substeps=None, displacement_step=None, **law_options):
    """Forces along a displacement path (Eqs. 62–63, the FE element's drive).

    alpha : (m,) approach (cm);  delta : (m,) or (m, 2) tangential displacement (cm).
    Begins by normal approach alone from zero to α[0].  Returns a
    :class:`PathResult` with ``.N`` and ``.T`` (kgf) at every point.
    """
    import time
    t0 = time.perf_counter()
    check_radius(radius)
    a = _check_path("alpha", alpha)
    if a.ndim != 1:
        raise ValueError(f"alpha must have shape (m,), got {a.shape}")
    m = a.shape[0]
    d2, one_d = _tangential("delta", delta, m)
    if displacement_step is not None and not (float(displacement_step) > 0):
        raise ValueError(f"displacement_step must be > 0 (cm), got {displacement_step!r}")
    lw = _law(law, material, radius, substeps, law_options)
    N0 = float(hertz.force(max(a[0], 0.0), lw.material, lw.radius))
    lw, s = _start(lw, N0, float(hertz.force(max(float(np.max(a)), 0.0), lw.material, lw.radius)))
    outN = np.zeros(m)
    outT = np.zeros((m, 2))
    slip = np.zeros(m, dtype=bool)
    pa, pd = float(a[0]), np.zeros(2)
    for i in range(m):
        dist = math.hypot(a[i] - pa, float(np.linalg.norm(d2[i] - pd)))
        if not (i == 0 and dist == 0.0):
            k = _n_sub(lw, dist, displacement_step, substeps)
            s, _ = lw.displacement_step(s, np.array([a[i]]), d2[i][None, :], substeps=k)
        outN[i] = np.real(s.N[0])
        outT[i] = np.real(s.T[0])
        slip[i] = bool(s.slip[0])
        pa, pd = float(a[i]), d2[i]
    TT = outT[:, 0] if one_d else outT
    dd = d2[:, 0] if one_d else d2
    return PathResult(np.array(a, dtype=float), dd, outN, TT, slip, lw, s, time.perf_counter() - t0)
