"""Assembly on a scikit-fem vector basis: the strain operator B, the internal force, the
consistent tangent into a CSR pattern built once per mesh, boundary tractions and the
statically determinate supports (report Chapter 7).

Generic in the dimension d of the mesh (quadrilaterals and hexahedra alike):
strains and stresses are Voigt vectors of n_v = d(d+1)/2 components in the order
of :mod:`skfem_granular.fe.voigt` (2-D: xx, yy, xy; 3-D: xx, yy, zz, yz, xz, xy;
engineering shear in strains, tensor shear in stresses).

Signs: tension positive (FE convention).  Units kgf/cm², cm.
"""
from __future__ import annotations

import numpy as np

from skfem_granular.fe import voigt

# scipy.sparse and scikit-fem are imported in the functions that use them:
# 0.3-0.45 s of every start (scipy's array-API set-up, scikit-fem's modules)
# that the commands without a finite-element run (--help, arrays, scm,
# schema, contact) need not pay.


class StiffnessPattern:
    """Sparsity pattern of an assembled stiffness, built once per mesh and DOF
    set, and the map from the element matrices to its CSR ``data``.

    ``pos[e, i, j]`` is the position in ``data`` of the element-matrix entry
    K_e[i, j] (element DOFs in scikit-fem's order), or ``nnz`` (a dump bin)
    when its row or column is not kept; assembly is then one
    ``np.bincount(pos, weights=Ke, minlength=nnz + 1)`` — no COO triplets, no
    sort, no duplicate summation per call.  Columns are sorted within each row
    (canonical CSR, as SuperLU and PARDISO expect).
    """

    def __init__(self, dofs, n, keep=None):
        nloc, nel = dofs.shape
        if keep is None:
            keep = np.arange(n)
        keep = np.asarray(keep, dtype=np.int64)
        fmap = np.full(n, -1, dtype=np.int64)
        fmap[keep] = np.arange(keep.size)
        m = keep.size
        d = fmap[dofs.T]                                      # (nel, nloc)
        r = np.broadcast_to(d[:, :, None], (nel, nloc, nloc)).ravel()
        c = np.broadcast_to(d[:, None, :], (nel, nloc, nloc)).ravel()
        ok = (r >= 0) & (c >= 0)
        key = r[ok] * m + c[ok]
        ukey = np.sort(key)                 # (np.unique's hash path is ~50x slower here)
        ukey = ukey[np.concatenate(([True], ukey[1:] != ukey[:-1]))]
        rows = ukey // m
        self.indices = (ukey - rows * m).astype(np.int32)
        self.indptr = np.searchsorted(rows, np.arange(m + 1)).astype(np.int32)
        self.nnz = int(ukey.size)
        pos = np.full(r.size, self.nnz, dtype=np.int64)
        pos[ok] = np.searchsorted(ukey, key)
        self.pos = pos
        self.shape = (m, m)
        self.keep = keep

    def fill(self, Ke):
        """CSR matrix of the element matrices ``Ke`` (nel, nloc, nloc) summed
        into the pattern (the index arrays are shared between calls)."""
        import scipy.sparse as sp      # third-party, lazy: see the imports above
        data = np.bincount(self.pos, weights=Ke.ravel(), minlength=self.nnz + 1)[:self.nnz]
        K = sp.csr_matrix((data, self.indices, self.indptr), shape=self.shape, copy=False)
        K.has_sorted_indices = True          # by construction (sorted keys)
        return K


class Assembler:
    """Strain operator and assembly on a vector basis of dimension d = 2 or 3."""

    def __init__(self, basis):
        self.basis = basis
        self.dim = d = int(basis.mesh.dim())
        self.n_voigt = nv = voigt.n_voigt(d)
        I, J = voigt.index_pairs(d)
        nloc = basis.Nbfun
        nel, nqp = basis.dx.shape
        B = np.zeros((nv, nloc, nel, nqp))
        for i in range(nloc):
            G = basis.basis[i][0].grad          # (d, d, nel, nqp): ∂u_c/∂x_k
            for a in range(nv):
                if I[a] == J[a]:
                    B[a, i] = G[I[a], I[a]]
                else:
                    B[a, i] = G[I[a], J[a]] + G[J[a], I[a]]
        self.B = B
        # the same operator element-major for the batched products of the
        # tangent: (nel, nqp, n_v, nloc) and its transpose (nel, nloc, n_v·nqp)
        self._Bq = np.ascontiguousarray(B.transpose(2, 3, 0, 1))
        self._BqT = np.ascontiguousarray(self._Bq.reshape(nel, nqp * nv, nloc).transpose(0, 2, 1))
        self.dx = basis.dx
        self.dofs = basis.element_dofs           # (nloc, nel)
        self.N = basis.N
        self.area = float(np.sum(self.dx))       # area in 2-D, volume in 3-D
        self._patterns = {}

    def strain(self, u):
        """FE strain at the quadrature points, (n_v, nel, nqp): [εxx, εyy, γxy]
        in 2-D, [εxx, εyy, εzz, γyz, γxz, γxy] in 3-D."""
        return np.einsum("aieq,ie->aeq", self.B, u[self.dofs], optimize=True)

    def force(self, sig):
        """Internal force vector ∫ Bᵀ σ dx (σ: (n_v, nel, nqp))."""
        fe_ = np.einsum("aieq,aeq,eq->ie", self.B, sig, self.dx, optimize=True)
        return np.bincount(self.dofs.ravel(), fe_.ravel(), minlength=self.N)

    def force_bound(self, s):
        """Componentwise bound on |∫ Bᵀ δσ dx| for stress errors
        |δσ_a| ≤ s_a (s: (n_v, nel, nqp), ≥ 0): ∫ |B|ᵀ s dx, summed over the
        elements where s is nonzero only."""
        e = np.flatnonzero(np.any(s > 0, axis=(0, 2)))
        if e.size == 0:
            return np.zeros(self.N)
        fe_ = np.einsum("aieq,aeq,eq->ie", np.abs(self.B[:, :, e]), s[:, e], self.dx[e], optimize=True)
        return np.bincount(self.dofs[:, e].ravel(), fe_.ravel(), minlength=self.N)

    def element_stiffness(self, D):
        """Element tangents K_e = Σ_q B_qᵀ D_q B_q dx_q, shape (nel, nloc, nloc),
        for D of shape (n_v, n_v, nel, nqp) (units of D × area)."""
        nel, nqp = self.dx.shape
        Dq = (D * self.dx).transpose(2, 3, 0, 1)             # (nel, nqp, n_v, n_v)
        DB = np.matmul(Dq, self._Bq)                         # (nel, nqp, n_v, nloc)
        return np.matmul(self._BqT, DB.reshape(nel, nqp * self.n_voigt, -1))

    def pattern(self, keep=None):
        """The :class:`StiffnessPattern` of the rows and columns ``keep``
        (default all DOFs), built on first use and cached."""
        k = None if keep is None else np.asarray(keep, dtype=np.int64)
        tag = None if k is None else (k.size, hash(k.tobytes()))
        p = self._patterns.get(tag)
        if p is None or (k is not None and not np.array_equal(p.keep, k)):
            p = StiffnessPattern(self.dofs, self.N, k)
            self._patterns[tag] = p
        return p

    def stiffness(self, D, keep=None):
        """Tangent ∫ Bᵀ D B dx as a CSR matrix (D: (n_v, n_v, nel, nqp)); with
        ``keep`` only the block of those rows and columns (e.g. the free DOFs),
        in the order given."""
        return self.pattern(keep).fill(self.element_stiffness(D))

    def average(self, field):
        """Area (3-D: volume) average of a quadrature field (…, nel, nqp)."""
        return np.sum(field * self.dx, axis=(-2, -1)) / self.area


def traction_vectors(mesh, element, intorder=4):
    """Load vectors of unit boundary tractions σ⁰·n, one per Voigt component:
    (n_v, N) for σ⁰ = e_xx, e_yy, e_xy in 2-D and e_xx, e_yy, e_zz, e_yz,
    e_xz, e_xy in 3-D (a unit shear component is σ⁰_ij = σ⁰_ji = 1).  The
    load of an FE stress vector σ⁰ (tension positive) is Σ_a σ⁰_a F[a]."""
    import skfem as fe                 # third-party, lazy: see the imports above
    d = int(mesh.dim())
    I, J = voigt.index_pairs(d)
    fb = fe.FacetBasis(mesh, element, facets=mesh.boundary_facets(), intorder=intorder)

    def form(i, j):
        if i == j:
            def f(v, w):
                return w.n[i] * v[i]
        else:
            def f(v, w):
                return w.n[j] * v[i] + w.n[i] * v[j]
        return fe.LinearForm(f)

    return np.stack([form(i, j).assemble(fb) for i, j in zip(I, J)])


def _nearest_node(p, x):
    return int(np.argmin(np.sum((p - np.asarray(x, dtype=float)[:, None]) ** 2, axis=0)))


def support_dofs(basis, L):
    """DOFs fixed to remove the rigid-body modes, statically determinate (a
    self-equilibrated load gives zero reactions; no uniform strain is
    restrained).

    2-D (3 DOFs): corner (0, 0) in x and y, corner (L, 0) in y.
    3-D (6 DOFs): corner (0, 0, 0) in x, y, z; corner (L, 0, 0) in y and z;
    corner (0, L, 0) in z.  (With u = ε·x + ω × x + t these fix t = 0,
    ω_z = −ε_xy, ω_y = ε_xz and ω_x = −ε_yz: every ε is free.  Fixing
    (0, L, 0) in x instead would restrain γxy and leave ω_x free.)
    """
    p = basis.mesh.p
    d = p.shape[0]
    nd = basis.nodal_dofs
    L = float(L)
    if d == 2:
        i0 = int(np.argmin(np.hypot(p[0], p[1])))
        i1 = int(np.argmin(np.hypot(p[0] - L, p[1])))
        return np.array([nd[0, i0], nd[1, i0], nd[1, i1]])
    if d == 3:
        i0 = _nearest_node(p, (0.0, 0.0, 0.0))
        i1 = _nearest_node(p, (L, 0.0, 0.0))
        i2 = _nearest_node(p, (0.0, L, 0.0))
        return np.array([nd[0, i0], nd[1, i0], nd[2, i0], nd[1, i1], nd[2, i1], nd[2, i2]])
    raise ValueError(f"support_dofs: mesh dimension must be 2 or 3, got {d}")


def dof_components(basis):
    """(N,) int: the displacement component (0 … d−1) each DOF of a vector
    basis carries (nodal, edge, facet and interior DOFs alike)."""
    comp = np.full(basis.N, -1, dtype=np.int64)
    for k, idx in enumerate(basis.split_indices()):
        comp[idx] = k
    if np.any(comp < 0):
        raise ValueError("basis has DOFs of no displacement component (not an ElementVector basis?)")
    return comp


def uniform_strain_displacement(basis, strain_voigt):
    """DOF vector of the displacement u = ε·x of the uniform FE strain
    ``strain_voigt`` ((n_v,) Voigt, engineering shear), for any d and any
    vector basis (uses ``basis.doflocs`` and :func:`dof_components`).  The
    origin stays put; the other DOFs of :func:`support_dofs` are zero only
    for an ε without shear (e.g. the isotropic start)."""
    x = basis.doflocs                                   # (d, N)
    d = x.shape[0]
    eps = np.asarray(strain_voigt, dtype=float)
    if eps.shape != (voigt.n_voigt(d),):
        raise ValueError(f"strain_voigt must have shape ({voigt.n_voigt(d)},), got {eps.shape}")
    E = voigt.voigt_to_strain(eps)                      # (d, d), tensor strain
    comp = dof_components(basis)
    return np.einsum("nk,kn->n", E[comp], x)
