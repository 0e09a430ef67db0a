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
import time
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


def _check_drive(radius, normal_name, normal, tangential_name, tangential, step_name, step, unit):
    """The checks both drives make: the radius, a normal path of shape (m,),
    a tangential path of shape (m,) or (m, 2), and a positive step (in
    ``unit``) if given.  Returns (normal, tangential (m, 2), 1-D?, m)."""
    check_radius(radius)
    a = _check_path(normal_name, normal)
    if a.ndim != 1:
        raise ValueError(f"{normal_name} must have shape (m,), got {a.shape}")
    m = a.shape[0]
    t2, one_d = _tangential(tangential_name, tangential, m)
    if step is not None and not (float(step) > 0):
        raise ValueError(f"{step_name} must be > 0 ({unit}), got {step!r}")
    return a, t2, one_d, m


def _walk(lw, s, normal, tangential, step, substeps, advance):
    """Walk a path point by point from state ``s`` (at normal[0], no
    tangential load): each leg from the previous point to the next in
    :func:`_n_sub` substeps by ``advance(state, normal (1,), tangential
    (1, 2), substeps) -> state``; yields (index, state at the point)."""
    prev_n, prev_t = float(normal[0]), np.zeros(2)
    for i in range(normal.shape[0]):
        dist = math.hypot(normal[i] - prev_n, float(np.linalg.norm(tangential[i] - prev_t)))
        if not (i == 0 and dist == 0.0):
            s = advance(s, np.array([normal[i]]), tangential[i][None, :],
                        substeps=_n_sub(lw, dist, step, substeps))
        yield i, s
        prev_n, prev_t = float(normal[i]), tangential[i]


def _compiled_force_path(lw, s, N, T2, step, substeps):
    """The whole path in one call of the law's compiled walker
    (``force_path``, the yield-cone plane kernel), with the substeps per leg
    of :func:`_walk`; None where the law has none (or runs numpy)."""
    path = getattr(lw, "force_path", None)
    if path is None:
        return None
    prev_n = np.concatenate([[N[0]], N[:-1]])
    prev_t = np.concatenate([np.zeros((1, 2)), T2[:-1]], axis=0)
    dist = np.hypot(N - prev_n, np.linalg.norm(T2 - prev_t, axis=1))
    ks = np.array([_n_sub(lw, float(d), step, substeps) for d in dist], dtype=np.int64)
    if dist[0] == 0.0:
        ks[0] = 0
    return path(s, N, T2, ks)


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
    t0 = time.perf_counter()
    N, T2, one_d, m = _check_drive(radius, "N", N, "T", T, "force_step", force_step, "kgf")
    if np.any(N < 0):
        raise ValueError("N must be >= 0 at every point (kgf, compression positive)")
    lw = _law(law, material, radius, substeps, law_options)
    lw, s = _start(lw, N[0], float(np.max(N)))
    compiled = _compiled_force_path(lw, s, N, T2, force_step, substeps)
    if compiled is not None:
        out_N, out_T, out_d, slip, s = compiled
        tang = out_d[:, 0] if one_d else out_d
        TT = out_T[:, 0] if one_d else out_T
        return PathResult(lw.hertz_approach(out_N), tang, np.array(N, dtype=float), TT, slip, lw, s,
                          time.perf_counter() - t0)
    out_a = np.zeros(m)
    out_d = np.zeros((m, 2))
    out_T = np.zeros((m, 2))
    slip = np.zeros(m, dtype=bool)
    for i, s in _walk(lw, s, N, T2, force_step, substeps, lw.force_step):
        out_a[i] = np.real(s.alpha[0])
        out_d[i] = np.real(s.delta[0])
        out_T[i] = np.real(s.T[0])
        slip[i] = bool(s.slip[0])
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
    t0 = time.perf_counter()
    a, d2, one_d, m = _check_drive(radius, "alpha", alpha, "delta", delta, "displacement_step",
                                   displacement_step, "cm")
    lw = _law(law, material, radius, substeps, law_options)
    N0 = float(hertz.force(max(a[0], 0.0), lw.material, lw.radius))
    lw, s = _start(lw, N0, float(hertz.force(max(float(np.max(a)), 0.0), lw.material, lw.radius)))
    outN = np.zeros(m)
    outT = np.zeros((m, 2))
    slip = np.zeros(m, dtype=bool)
    step = lambda s, a1, d1, substeps: lw.displacement_step(s, a1, d1, substeps=substeps)[0]  # noqa: E731
    for i, s in _walk(lw, s, a, d2, displacement_step, substeps, step):
        outN[i] = np.real(s.N[0])
        outT[i] = np.real(s.T[0])
        slip[i] = bool(s.slip[0])
    TT = outT[:, 0] if one_d else outT
    dd = d2[:, 0] if one_d else d2
    return PathResult(np.array(a, dtype=float), dd, outN, TT, slip, lw, s, time.perf_counter() - t0)
