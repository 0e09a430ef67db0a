"""Orientations of cubic arrays in 3-D and orientation averages of their
stiffness (report Chapter 5: the regular arrays and their elastic moduli;
Chapter 7: the aggregate of rotated arrays).

A simple cubic (sc) array, and every array of cubic symmetry, is unchanged by
the 24 rotations of the cube group O, so its orientations form SO(3)/O.  Two
samplers give one rotation per array (:func:`sample_orientations`):

``"random"``
    Independent draws uniform in SO(3) (Haar measure:
    ``scipy.spatial.transform.Rotation.random`` with
    ``numpy.random.default_rng(seed)``).  The orientation average of n draws
    approaches the isotropic average as 1/√n.
``"icosahedral"``
    The 60 rotations of the icosahedral group I (``Rotation.create_group("I")``),
    each used ⌊n/60⌋ times, plus n mod 60 of them drawn without replacement,
    in a random order (by ``seed``).  The group I has no invariant
    polynomial of degree 4, so its average cancels the l = 4 (anisotropic)
    harmonics of a cubic stiffness exactly: when n is a multiple of 60 the
    Voigt and the Reuss averages of a cubic stiffness are isotropic to
    round-off.  Otherwise the remainder leaves an anisotropy of order
    (n mod 60)/n of the single array's.

Rotation convention (that of :mod:`skfem_granular.fe.voigt`): Q (…, 3, 3)
has the array's axes 1, 2, 3 as its rows, in global components, so a
stiffness given in the array axes is ``voigt.rotate_stiffness(D_axes, Q)`` in
global axes.  For a scipy rotation R (a vector of the array frame goes to
R v in the global frame) Q = Rᵀ.

Averages (Hill 1952): Voigt ⟨D⟩ (uniform strain) and Reuss ⟨D⁻¹⟩⁻¹ (uniform
stress).  For a cubic D (C11, C12, C44, engineering shear) the isotropic
averages are K = (C11 + 2 C12)/3 (both), G_V = (C11 − C12 + 3 C44)/5 and
G_R = 5 (C11 − C12) C44 / (4 C44 + 3 (C11 − C12)) (:func:`cubic_bounds`).

Units: those of the stiffness (kgf/cm²).
"""
from __future__ import annotations

import numbers

import numpy as np

from skfem_granular.fe import voigt

# scipy.spatial.transform is imported where rotations are drawn (as scipy.sparse
# in fe.assembly): the command line imports this module and need not pay for it.

__all__ = [
    "ORIENTATION_SAMPLERS", "cube_group", "icosahedral_group", "sample_orientations",
    "voigt_average", "reuss_average", "isotropic_moduli", "stiffness_of_moduli",
    "anisotropy", "cubic_constants", "cubic_bounds",
]

#: Samplers of :func:`sample_orientations`.
ORIENTATION_SAMPLERS = ("random", "icosahedral")


def _q_of(rot):
    """Q = Rᵀ (rows: the array axes in global components) of scipy rotations."""
    return np.ascontiguousarray(np.swapaxes(rot.as_matrix(), -1, -2))


def _rotation():
    """scipy's Rotation (third-party, lazy: see the imports above)."""
    from scipy.spatial.transform import Rotation
    return Rotation


def cube_group():
    """The 24 proper rotations of the cube (group O) as Q (24, 3, 3): the
    symmetries of a cubic array."""
    return _q_of(_rotation().create_group("O"))


def icosahedral_group():
    """The 60 proper rotations of the icosahedron (group I) as Q (60, 3, 3)."""
    return _q_of(_rotation().create_group("I"))


def _check_count(n):
    if not (isinstance(n, numbers.Integral) and not isinstance(n, bool) and n >= 1):
        raise ValueError(f"n (number of orientations) must be an integer >= 1, got {n!r}")
    return int(n)


def sample_orientations(n, orientations="random", seed=0):
    """n rotations Q (n, 3, 3) of the sampler ``orientations`` (see the
    module docstring: "random" uniform in SO(3), "icosahedral" the 60
    rotations of I as evenly as n allows), reproducible by ``seed``
    (an integer >= 0)."""
    n = _check_count(n)
    if not (isinstance(seed, numbers.Integral) and not isinstance(seed, bool) and seed >= 0):
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if orientations not in ORIENTATION_SAMPLERS:
        raise ValueError(f"orientations must be one of {', '.join(ORIENTATION_SAMPLERS)}, "
                         f"got {orientations!r}")
    rng = np.random.default_rng(int(seed))
    if orientations == "random":
        return _q_of(_rotation().random(n, rng=rng))
    group = icosahedral_group()
    m = group.shape[0]
    idx = np.concatenate([np.repeat(np.arange(m), n // m), rng.choice(m, size=n % m, replace=False)])
    return group[rng.permutation(idx)]


def voigt_average(D_axes, Q):
    """Voigt average ⟨D⟩ (6, 6) of the stiffness D_axes (6, 6, in the array
    axes) over the rotations Q (n, 3, 3) (uniform strain)."""
    return voigt.rotate_stiffness(D_axes, Q).mean(axis=0)


def reuss_average(D_axes, Q):
    """Reuss average ⟨D⁻¹⟩⁻¹ (6, 6) over the rotations Q (uniform stress)."""
    S = np.linalg.inv(np.asarray(D_axes, dtype=float))
    return np.linalg.inv(voigt.rotate_compliance(S, Q).mean(axis=0))


def _check_6x6(D, name="D"):
    D = np.asarray(D, dtype=float)
    if D.shape[-2:] != (6, 6):
        raise ValueError(f"{name} must be a 3-D Voigt stiffness of shape (..., 6, 6), got {D.shape}")
    return D


def isotropic_moduli(D):
    """(K, G) of the isotropic part of the stiffness D (…, 6, 6) (the
    orthogonal projection on the isotropic tensors, i.e. the Voigt average over
    all of SO(3)): K = C_iijj/9, G = (C_ijij − C_iijj/3)/10, in Voigt terms
    K = Σ_{i,j≤3} D_ij / 9 and G = (Σ D_nn + 2 Σ D_ss − 3K)/10 (n normal,
    s shear components; engineering shear, so the isotropic D_ss = G)."""
    D = _check_6x6(D)
    nb = D[..., :3, :3]
    c_iijj = nb.sum(axis=(-1, -2))
    c_ijij = np.trace(nb, axis1=-2, axis2=-1) + 2.0 * np.trace(D[..., 3:, 3:], axis1=-2, axis2=-1)
    return c_iijj / 9.0, (c_ijij - c_iijj / 3.0) / 10.0


def stiffness_of_moduli(K, G):
    """The isotropic 6 × 6 stiffness of bulk modulus K and shear modulus G
    (engineering shear: the shear diagonal is G)."""
    K = np.asarray(K, dtype=float)
    G = np.asarray(G, dtype=float)
    lam = K - 2.0 * G / 3.0
    D = np.zeros(np.broadcast(K, G).shape + (6, 6))
    D[..., :3, :3] = lam[..., None, None]
    for a in range(3):
        D[..., a, a] = lam + 2.0 * G
        D[..., 3 + a, 3 + a] = G
    return D


def _mandel(D):
    w = np.where(voigt.shear_mask(3), np.sqrt(2.0), 1.0)
    return D * w[:, None] * w[None, :]


def anisotropy(D):
    """‖D − D_iso‖ / ‖D‖ in the Mandel (rotation-invariant Frobenius) norm,
    D_iso the isotropic part (:func:`isotropic_moduli`): 0 for an isotropic
    stiffness."""
    D = _check_6x6(D)
    M = _mandel(D)
    Mi = _mandel(stiffness_of_moduli(*isotropic_moduli(D)))
    return np.linalg.norm(M - Mi, axis=(-2, -1)) / np.linalg.norm(M, axis=(-2, -1))


def cubic_constants(D, rtol=1e-12):
    """(C11, C12, C44) of a stiffness of cubic symmetry in its cube axes;
    ValueError if D is not cubic (to ``rtol`` of its largest entry)."""
    D = _check_6x6(D)
    if D.ndim != 2:
        raise ValueError(f"D must be one (6, 6) stiffness, got shape {D.shape}")
    C11, C12, C44 = D[0, 0], D[0, 1], D[3, 3]
    ref = np.zeros((6, 6))
    ref[:3, :3] = C12
    for a in range(3):
        ref[a, a] = C11
        ref[3 + a, 3 + a] = C44
    if np.abs(D - ref).max() > rtol * np.abs(D).max():
        raise ValueError("D must have cubic symmetry in its axes (C11 = C22 = C33, C12 = C13 = C23, "
                         "C44 = C55 = C66, no other entries)")
    return float(C11), float(C12), float(C44)


def cubic_bounds(D):
    """Isotropic averages of a cubic stiffness D (6, 6) over SO(3):
    dict(K, G_voigt, G_reuss, G_hill) — the Voigt and Reuss bounds of the
    shear modulus of an isotropic aggregate of such arrays (kgf/cm²)."""
    C11, C12, C44 = cubic_constants(D)
    Cp = C11 - C12
    Gv = (Cp + 3.0 * C44) / 5.0
    Gr = 5.0 * Cp * C44 / (4.0 * C44 + 3.0 * Cp)
    return dict(K=(C11 + 2.0 * C12) / 3.0, G_voigt=Gv, G_reuss=Gr, G_hill=0.5 * (Gv + Gr))
