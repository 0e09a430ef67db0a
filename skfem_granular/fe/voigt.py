"""Voigt algebra for d = 2 and 3 in one place (report Chapter 7).

A symmetric d × d tensor is stored as a vector of n_v = d(d+1)/2 components,
in the order

* d = 2: xx, yy, xy;
* d = 3: xx, yy, zz, yz, xz, xy

(the normal components first, then the shear of the pair (i, j) that leaves
out axis k = 0, 1, 2 in turn — the usual order of Abaqus' ``ddsdde`` in 2-D
and of the Voigt notation in 3-D; d = 1 is the single component xx).

Strain vectors carry the *engineering* shear γ_ij = 2 ε_ij; stress vectors
carry the *tensor* shear σ_ij.  With these, σ·ε (the dot product of the two
vectors) is the energy density σ:ε, and a tangent D maps strain vectors to
stress vectors.

A rotation is given by an orthogonal matrix Q (…, d, d) whose rows are the
new axes in global components (Q = [[c, s], [−s, c]] for the 2-D axes at
β counter-clockwise from x); a tensor then goes to the new axes as
A_axes = Q A Qᵀ.  In Voigt form (:func:`strain_transform`,
:func:`stress_transform`)::

    ε_axes = Tε ε_global          σ_axes = Tσ σ_global,  Tσ = Tε⁻ᵀ
    σ_global = Tεᵀ σ_axes         D_global = Tεᵀ D_axes Tε
    ε_global = Tσᵀ ε_axes         S_global = Tσᵀ S_axes Tσ   (S = D⁻¹)

Tε and Tσ are the Bond matrices of Q (any d, so also the 6 × 6 of a 3-D
rotation); :func:`rotate_stiffness` and :func:`rotate_compliance` apply them.

Everything is vectorised over leading axes.  Signs do not matter here (the
algebra is the same for tension or compression positive).
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "n_voigt", "dim_of", "index_pairs", "shear_mask", "kronecker",
    "rotation_2d", "strain_transform", "stress_transform", "rotate_stiffness", "rotate_compliance",
    "stress_to_voigt", "strain_to_voigt", "voigt_to_stress", "voigt_to_strain",
    "principal",
]

_PAIRS = {
    1: ((0, 0),),
    2: ((0, 0), (1, 1), (0, 1)),
    3: ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)),
}
_DIM_OF = {1: 1, 3: 2, 6: 3}


def n_voigt(d):
    """Number of Voigt components d(d+1)/2 of a symmetric d × d tensor."""
    d = int(d)
    if d not in _PAIRS:
        raise ValueError(f"dimension must be 1, 2 or 3, got {d!r}")
    return d * (d + 1) // 2


def dim_of(nv):
    """The dimension d of n_v Voigt components (1 → 1, 3 → 2, 6 → 3)."""
    try:
        return _DIM_OF[int(nv)]
    except KeyError:
        raise ValueError(f"{nv!r} is not a number of Voigt components (1, 3 or 6)") from None


def index_pairs(d):
    """Tensor indices (I, J), each (n_v,) int arrays, of the Voigt components
    of dimension d, in the order of this module (I ≤ J)."""
    n_voigt(d)
    p = np.array(_PAIRS[int(d)], dtype=np.intp)
    return p[:, 0], p[:, 1]


def shear_mask(d):
    """(n_v,) bool: True for the shear components."""
    I, J = index_pairs(d)
    return I != J


def kronecker(d):
    """The unit tensor δ_ij in Voigt form, (n_v,) floats ([1, 1, 0] in 2-D,
    [1, 1, 1, 0, 0, 0] in 3-D) — the same vector for strain and stress."""
    return (~shear_mask(d)).astype(float)


def rotation_2d(beta_deg):
    """Q (…, 2, 2) of the 2-D axes at β degrees counter-clockwise from x:
    rows axis 1 = (c, s), axis 2 = (−s, c)."""
    b = np.deg2rad(np.asarray(beta_deg, dtype=float))
    c, s = np.cos(b), np.sin(b)
    Q = np.empty(b.shape + (2, 2))
    Q[..., 0, 0] = c
    Q[..., 0, 1] = s
    Q[..., 1, 0] = -s
    Q[..., 1, 1] = c
    return Q


def _sym_products(Q):
    """A[…, a, b] = Q_ik Q_jl + Q_il Q_jk with (i, j) the pair of a, (k, l) that of b."""
    Q = np.asarray(Q, dtype=float)
    d = Q.shape[-1]
    if Q.ndim < 2 or Q.shape[-2] != d:
        raise ValueError(f"Q must have shape (..., d, d), got {Q.shape}")
    I, J = index_pairs(d)
    a_i, a_j = I[:, None], J[:, None]
    b_k, b_l = I[None, :], J[None, :]
    return Q[..., a_i, b_k] * Q[..., a_j, b_l] + Q[..., a_i, b_l] * Q[..., a_j, b_k], I != J


def strain_transform(Q):
    """Strain transformation Tε (…, n_v, n_v) of the rotation Q (…, d, d):
    ε_axes = Tε ε_global for engineering-shear strain vectors.  Also
    σ_global = Tεᵀ σ_axes and D_global = Tεᵀ D_axes Tε.

    Tε[a, b] = (Q_ik Q_jl + Q_il Q_jk) · (1 if a is a shear else ½), with
    (i, j) the indices of component a and (k, l) those of b; in 2-D with
    :func:`rotation_2d` these are the familiar c², s², cs, −2cs, c² − s²
    (exactly: the factors ½ and 2 are powers of two)."""
    A, sh = _sym_products(Q)
    return A * np.where(sh, 1.0, 0.5)[:, None]


def stress_transform(Q):
    """Stress transformation Tσ (…, n_v, n_v) of the rotation Q:
    σ_axes = Tσ σ_global for tensor-shear stress vectors; Tσ = Tε⁻ᵀ.

    Tσ[a, b] = (Q_ik Q_jl + Q_il Q_jk) · (1 if b is a shear else ½)."""
    A, sh = _sym_products(Q)
    return A * np.where(sh, 1.0, 0.5)[None, :]


def rotate_stiffness(D_axes, Q):
    """Stiffness in global components of a stiffness given in the axes of Q:
    D_global = Tεᵀ D_axes Tε with the Bond matrix Tε = :func:`strain_transform`
    (…, n_v, n_v); D acts on engineering-shear strains, as everywhere here,
    so the rotated tensor is C'_ijkl = Q_pi Q_qj Q_rk Q_sl C_pqrs exactly.

    ``D_axes`` (…, n_v, n_v) and ``Q`` (…, d, d) broadcast over their leading
    axes (one stiffness and many rotations, or one per rotation).  Units are
    those of ``D_axes`` (kgf/cm² in the models of the report, Chapter 7)."""
    T = strain_transform(Q)
    D = np.asarray(D_axes, dtype=float)
    if D.shape[-2:] != T.shape[-2:]:
        raise ValueError(f"D_axes must have shape (..., {T.shape[-1]}, {T.shape[-1]}) for Q of shape "
                         f"{np.shape(Q)}, got {D.shape}")
    return np.swapaxes(T, -1, -2) @ D @ T


def rotate_compliance(S_axes, Q):
    """Compliance in global components of a compliance (ε = S σ, engineering
    shear strain) given in the axes of Q: S_global = Tσᵀ S_axes Tσ with
    Tσ = :func:`stress_transform` = Tε⁻ᵀ, so that
    ``rotate_compliance(inv(D), Q) = inv(rotate_stiffness(D, Q))``."""
    T = stress_transform(Q)
    S = np.asarray(S_axes, dtype=float)
    if S.shape[-2:] != T.shape[-2:]:
        raise ValueError(f"S_axes must have shape (..., {T.shape[-1]}, {T.shape[-1]}) for Q of shape "
                         f"{np.shape(Q)}, got {S.shape}")
    return np.swapaxes(T, -1, -2) @ S @ T


def _to_voigt(T, shear_factor):
    T = np.asarray(T)
    d = T.shape[-1]
    if T.ndim < 2 or T.shape[-2] != d:
        raise ValueError(f"tensor must have shape (..., d, d), got {T.shape}")
    I, J = index_pairs(d)
    v = T[..., I, J]
    if shear_factor != 1:
        v = v * np.where(I != J, shear_factor, 1.0)
    return v


def _from_voigt(v, shear_factor, axis):
    v = np.moveaxis(np.asarray(v), axis, -1)
    d = dim_of(v.shape[-1])
    I, J = index_pairs(d)
    if shear_factor != 1:
        v = v * np.where(I != J, shear_factor, 1.0)
    T = np.empty(v.shape[:-1] + (d, d), dtype=v.dtype)
    T[..., I, J] = v
    T[..., J, I] = v
    return T


def stress_to_voigt(S):
    """Stress vector (…, n_v) of the symmetric tensor S (…, d, d) (tensor
    shear; only the upper triangle is read)."""
    return _to_voigt(S, 1)


def strain_to_voigt(E):
    """Strain vector (…, n_v) of the symmetric tensor E (…, d, d): shear
    components γ_ij = 2 E_ij (only the upper triangle is read)."""
    return _to_voigt(E, 2.0)


def voigt_to_stress(v, axis=-1):
    """Symmetric tensor (…, d, d) of the stress vector(s) ``v`` whose
    components lie along ``axis`` (tensor shear)."""
    return _from_voigt(v, 1, axis)


def voigt_to_strain(v, axis=-1):
    """Symmetric tensor (…, d, d) of the strain vector(s) ``v`` whose
    components lie along ``axis`` (engineering shear: E_ij = γ_ij / 2)."""
    return _from_voigt(v, 0.5, axis)


def principal(v, kind="stress", axis=-1):
    """Principal values and directions of symmetric tensors given in Voigt
    form, components along ``axis``; ``kind`` "stress" (tensor shear) or
    "strain" (engineering shear; the values are tensor principal strains).

    Returns (values (…, d) ascending, directions (…, d, d)) with
    ``directions[..., :, k]`` the unit vector of ``values[..., k]`` (as
    :func:`numpy.linalg.eigh`)."""
    if kind == "stress":
        T = voigt_to_stress(v, axis)
    elif kind == "strain":
        T = voigt_to_strain(v, axis)
    else:
        raise ValueError(f"kind must be 'stress' or 'strain', got {kind!r}")
    return np.linalg.eigh(T)
