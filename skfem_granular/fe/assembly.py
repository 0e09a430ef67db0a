"""Assembly on a scikit-fem vector basis: the strain operator B, the internal force, the
consistent tangent into a CSR pattern built once per mesh, boundary tractions and the
statically determinate supports (report Chapter 7).

Signs: tension positive (FE convention).  Units kgf/cm², cm.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import skfem as fe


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
        data = np.bincount(self.pos, weights=Ke.ravel(), minlength=self.nnz + 1)[:self.nnz]
        K = sp.csr_matrix((data, self.indices, self.indptr), shape=self.shape, copy=False)
        K.has_sorted_indices = True          # by construction (sorted keys)
        return K


class Assembler:
    """Strain operator and assembly on a vector quadrilateral basis."""

    def __init__(self, basis):
        self.basis = basis
        nloc = basis.Nbfun
        nel, nqp = basis.dx.shape
        B = np.zeros((3, nloc, nel, nqp))
        for i in range(nloc):
            G = basis.basis[i][0].grad          # (2, 2, nel, nqp): ∂u_c/∂x_d
            B[0, i] = G[0, 0]
            B[1, i] = G[1, 1]
            B[2, i] = G[0, 1] + G[1, 0]
        self.B = B
        # the same operator element-major for the batched products of the
        # tangent: (nel, nqp, 3, nloc) and its transpose (nel, nloc, 3·nqp)
        self._Bq = np.ascontiguousarray(B.transpose(2, 3, 0, 1))
        self._BqT = np.ascontiguousarray(self._Bq.reshape(nel, nqp * 3, nloc).transpose(0, 2, 1))
        self.dx = basis.dx
        self.dofs = basis.element_dofs           # (nloc, nel)
        self.N = basis.N
        self.area = float(np.sum(self.dx))
        self._patterns = {}

    def strain(self, u):
        """[εxx, εyy, γxy] at the quadrature points, (3, nel, nqp)."""
        return np.einsum("aieq,ie->aeq", self.B, u[self.dofs], optimize=True)

    def force(self, sig):
        """Internal force vector ∫ Bᵀ σ dx."""
        fe_ = np.einsum("aieq,aeq,eq->ie", self.B, sig, self.dx, optimize=True)
        return np.bincount(self.dofs.ravel(), fe_.ravel(), minlength=self.N)

    def element_stiffness(self, D):
        """Element tangents K_e = Σ_q B_qᵀ D_q B_q dx_q, shape (nel, nloc, nloc),
        for D of shape (3, 3, nel, nqp) (units of D × area)."""
        nel, nqp = self.dx.shape
        Dq = (D * self.dx).transpose(2, 3, 0, 1)             # (nel, nqp, 3, 3)
        DB = np.matmul(Dq, self._Bq)                         # (nel, nqp, 3, nloc)
        return np.matmul(self._BqT, DB.reshape(nel, nqp * 3, -1))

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
        """Tangent ∫ Bᵀ D B dx as a CSR matrix (D: (3, 3, nel, nqp)); with
        ``keep`` only the block of those rows and columns (e.g. the free DOFs),
        in the order given."""
        return self.pattern(keep).fill(self.element_stiffness(D))

    def average(self, field):
        """Area average of a quadrature field (…, nel, nqp)."""
        return np.sum(field * self.dx, axis=(-2, -1)) / self.area


def traction_vectors(mesh, element, intorder=4):
    """Load vectors of unit boundary tractions σ⁰·n for σ⁰ = e_xx, e_yy, e_xy."""
    fb = fe.FacetBasis(mesh, element, facets=mesh.boundary_facets(), intorder=intorder)

    @fe.LinearForm
    def Lxx(v, w):
        return w.n[0] * v[0]

    @fe.LinearForm
    def Lyy(v, w):
        return w.n[1] * v[1]

    @fe.LinearForm
    def Lxy(v, w):
        return w.n[1] * v[0] + w.n[0] * v[1]

    return np.stack([Lxx.assemble(fb), Lyy.assemble(fb), Lxy.assemble(fb)])


def support_dofs(basis, L):
    """DOFs fixed to remove rigid-body modes: corner (0, 0) in x and y, corner
    (L, 0) in y."""
    p = basis.mesh.p
    i0 = int(np.argmin(np.hypot(p[0], p[1])))
    i1 = int(np.argmin(np.hypot(p[0] - L, p[1])))
    nd = basis.nodal_dofs
    return np.array([nd[0, i0], nd[1, i0], nd[1, i1]])
