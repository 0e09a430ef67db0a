"""The stress-uniformity view of a 3-D run: how the element stresses of a
box of cubic arrays spread about the applied stress (the 3-D counterpart of
the report's element-stress figures, Chapter 8, Figs. 62–64 and
Appendix G).

For the applied stress S (compression positive, kgf/cm²) take its principal
axes as the 3-D paths define them (:mod:`skfem_granular.loading.axes3d`):
σ1 along d1 at α from z in the x–z plane, σ2 along y, σ3 along d3, with α
read off the applied stress (α = ½ atan2(2σxz, σzz − σxx): 0 for triaxial
compression, 90° for extension, the path's α in cyclic shear while τ > 0).
Every element e (its volume-weighted mean stress S_e over its Gauss
points) gives two ratios to the applied value in the same axes:

* ``sigma1``: (d1·S_e·d1) / σ1;
* ``tau``: ((d1·S_e·d1 − d3·S_e·d3)/2) / τ, τ = (σ1 − σ3)/2 (absent when
  the applied stress is isotropic, τ = 0).

Both are 1 in every element of a homogeneous box (all arrays in one
orientation).  Under traction boundary conditions the volume average of the
FE stress equals the applied stress (equilibrium, ∫σ dV = ∮ x ⊗ t dA), so
the volume-weighted means of both ratios are 1 to the solver's tolerance
whatever the orientations: the spread (std, min, max) is the view's
content.

:func:`uniformity` computes the statistics of one step;
:class:`UniformityRecorder` keeps the element stresses of the last step and
of the step of the largest load (largest τ, then largest mean stress p; the
first of equal ones) while a run goes; :func:`stress_histogram_png` draws
the histograms with the applied value marked.  Stress kgf/cm²; FE stresses (tension positive)
are passed in and negated here.
"""
from __future__ import annotations

import math

import numpy as np

from skfem_granular.figures.canvas import label, new_figure, save

__all__ = ["element_mean_stress", "applied_axes", "element_ratios", "uniformity", "UniformityRecorder",
           "stress_histogram_png"]


def _tensor(v):
    """3×3 (…, 3, 3) tensors of Voigt (…, 6) stresses [xx, yy, zz, yz, xz, xy]."""
    v = np.asarray(v, dtype=float)
    if v.shape[-1] != 6:
        raise ValueError(f"stresses must be 3-D Voigt vectors (…, 6), got shape {v.shape}")
    xx, yy, zz, yz, xz, xy = np.moveaxis(v, -1, 0)
    return np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2)


def element_mean_stress(stress, dx):
    """Volume-weighted element means (n_el, 6) of the Gauss-point stresses
    ``stress`` (6, n_el, n_qp) with the quadrature weights × det J ``dx``
    (n_el, n_qp), and the element volumes (n_el,) (cm³)."""
    stress = np.asarray(stress, dtype=float)
    dx = np.asarray(dx, dtype=float)
    if stress.ndim != 3 or stress.shape[0] != 6 or stress.shape[1:] != dx.shape:
        raise ValueError(f"stress must be (6, n_el, n_qp) and dx (n_el, n_qp), got {stress.shape} and {dx.shape}")
    vol = dx.sum(axis=1)
    return np.einsum("ceq,eq->ec", stress, dx) / vol[:, None], vol


def applied_axes(applied):
    """(α in degrees, d1, d3, σ1, σ3, τ) of an applied stress (3, 3),
    compression positive, whose y axis is principal: the module docstring's
    axes.  A stress with y shears is resolved on its own principal axes
    (eigenvectors of the largest and smallest principal values)."""
    S = np.asarray(applied, dtype=float)
    if abs(S[0, 1]) + abs(S[1, 2]) > 1e-12 * max(np.abs(S).max(), 1e-300):
        v = np.linalg.eigh(S)[1]
        d1, d3 = v[:, 2], v[:, 0]
        alpha = math.degrees(math.acos(min(abs(d1[2]), 1.0)))
    else:
        alpha = 0.5 * math.degrees(math.atan2(2.0 * S[0, 2], S[2, 2] - S[0, 0])) % 180.0
        a = math.radians(alpha)
        d1 = np.array([math.sin(a), 0.0, math.cos(a)])
        d3 = np.array([math.cos(a), 0.0, -math.sin(a)])
    s1, s3 = float(d1 @ S @ d1), float(d3 @ S @ d3)
    return alpha, d1, d3, s1, s3, 0.5 * (s1 - s3)


def element_ratios(element_stress_fe, applied_fe):
    """The element/applied ratios of ``sigma1`` and ``tau`` (module
    docstring; ``tau`` None when τ ≤ 10⁻¹² σ1) of the element stresses
    (n_el, 6) against the applied stress (6,), both FE Voigt (tension
    positive), with the applied axes: (ratios dict, α, σ1, τ)."""
    Se = -_tensor(element_stress_fe)
    alpha, d1, d3, s1, _, tau = applied_axes(-_tensor(applied_fe))
    e1 = np.einsum("i,eij,j->e", d1, Se, d1)
    e3 = np.einsum("i,eij,j->e", d3, Se, d3)
    r = dict(sigma1=e1 / s1, tau=(0.5 * (e1 - e3) / tau) if tau > 1e-12 * abs(s1) else None)
    return r, alpha, s1, tau


def _stats(x, vol):
    w = vol / vol.sum()
    m = float(w @ x)
    return dict(mean=m, std=float(math.sqrt(max(w @ (x - m) ** 2, 0.0))), min=float(x.min()), max=float(x.max()))


def uniformity(element_stress_fe, applied_fe, volumes=None):
    """Statistics of one step: {``alpha`` (degrees), ``sigma1_applied``,
    ``tau_applied`` (kgf/cm², compression positive), ``sigma1`` and ``tau``:
    {mean, std, min, max} of the element/applied ratio (mean and std
    volume-weighted with the element ``volumes``, equal volumes by default;
    ``tau`` None for an isotropic applied stress)}."""
    r, alpha, s1, tau = element_ratios(element_stress_fe, applied_fe)
    vol = np.ones(len(r["sigma1"])) if volumes is None else np.asarray(volumes, dtype=float)
    return dict(alpha=alpha, sigma1_applied=s1, tau_applied=tau, sigma1=_stats(r["sigma1"], vol),
                tau=None if r["tau"] is None else _stats(r["tau"], vol))


class UniformityRecorder:
    """Keeps the element mean stresses of the last step and of the step of
    the largest load (largest τ of the applied stress, then largest p; the
    first such step) as a run goes: :meth:`record` per committed step,
    :meth:`summary` at the end."""

    def __init__(self):
        self.last = self.peak = None

    def record(self, step, applied_fe, stress, dx):
        """One committed step: its number, the applied FE stress (6,) and the
        Gauss-point FE stresses (6, n_el, n_qp) with ``dx`` (n_el, n_qp)."""
        se, vol = element_mean_stress(stress, dx)
        applied_fe = np.asarray(applied_fe, dtype=float)
        S = -_tensor(applied_fe)
        tau = applied_axes(S)[5]
        key = (abs(tau), float(np.trace(S)) / 3.0)
        rec = dict(step=int(step), applied=applied_fe.copy(), element_stress=se, volumes=vol, key=key)
        self.last = rec
        if self.peak is None or self._larger(key, self.peak["key"]):
            self.peak = rec

    @staticmethod
    def _larger(key, than, rel=1e-9):
        """A larger load: τ larger, or τ equal and p larger, beyond ``rel`` ×
        (τ + p) (the peaks of a cycle equal to round-off keep the first)."""
        eps = rel * (abs(than[0]) + abs(than[1]))
        if key[0] > than[0] + eps:
            return True
        return key[0] >= than[0] - eps and key[1] > than[1] + eps

    def samples(self):
        """[(name, record)]: the peak step and the last step (one entry when
        they are the same step)."""
        if self.last is None:
            return []
        if self.peak["step"] == self.last["step"]:
            return [("peak, last", self.last)]
        return [("peak", self.peak), ("last", self.last)]

    def summary(self):
        """{``peak``: …, ``last``: …} of :func:`uniformity` with the step
        numbers (``step``); {} before any step."""
        out = {}
        for name, rec in ((("peak", self.peak), ("last", self.last)) if self.last is not None else ()):
            out[name] = dict(step=rec["step"], **uniformity(rec["element_stress"], rec["applied"], rec["volumes"]))
        return out


def stress_histogram_png(path, recorder, title="element stress against the applied stress", bins=20):
    """Histograms of the element/applied ratios of σ1 and τ (module
    docstring) at the recorder's steps, the applied value (ratio 1) marked;
    returns the written path."""
    fig, axes = new_figure(1, 2, size=(9.6, 3.8))
    for a, key, name in ((axes[0], "sigma1", "σ1 along d1"), (axes[1], "tau", "τ = (σ1 − σ3)/2")):
        drawn = False
        for which, rec in recorder.samples():
            r, alpha, s1, tau = element_ratios(rec["element_stress"], rec["applied"])
            x = r[key]
            if x is None:
                continue
            applied = s1 if key == "sigma1" else tau
            a.hist(x, bins=bins, weights=rec["volumes"] / rec["volumes"].sum(), histtype="step", lw=1.2,
                   label=f"step {rec['step']} ({which}): applied {applied:.4g} kgf/cm², α = {alpha:.1f}°")
            drawn = True
        a.axvline(1.0, color="k", ls="--", lw=0.8, label="applied")
        label(a, f"element {name} / applied", "volume fraction", title=name, legend=6 if drawn else None)
    fig.suptitle(title, fontsize=9)
    return save(fig, path)
