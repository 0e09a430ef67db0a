"""A medium of different cells on different elements, presented to the FE
core as one cell (:mod:`skfem_granular.fe.cells.protocol`).

Every call is dispatched to the parts on their elements and the results are
gathered into mesh-wide arrays, so the core needs no change.
"""
from __future__ import annotations

import numpy as np

from skfem_granular.fe.cells.protocol import HISTORY_KEYS


class MixedCell:
    """Cells on disjoint sets of elements.

    Parameters
    ----------
    parts : list of (elements, cell): an index array of the mesh's elements
        and the cell of those elements (``cell.n_el == len(elements)``, its
        element k being mesh element ``elements[k]``).  Together the parts
        cover every element exactly once; all share n_voigt and n_qp.

    ``fields`` gathers, for every name any part gives, the part arrays along
    the element axis (shape (…, n_el, n_qp)); points of parts that lack a
    name hold NaN (floats), False (booleans) or 0 (integers).  ``history``
    combines the parts' counters by the rules of
    :data:`~skfem_granular.fe.cells.protocol.HISTORY_KEYS` (an unknown key:
    the largest).  ``initial_strain`` is the parts' value when they agree,
    else the mean of the normal start strain over all points (the start is
    then not uniform).
    """

    def __init__(self, parts):
        parts = [(np.asarray(idx, dtype=np.int64).ravel(), cell) for idx, cell in parts]
        if not parts:
            raise ValueError("MixedCell needs at least one part")
        self.parts = parts
        self.n_voigt = int(parts[0][1].n_voigt)
        self.n_qp = int(parts[0][1].n_qp)
        for idx, cell in parts:
            if int(cell.n_voigt) != self.n_voigt or int(cell.n_qp) != self.n_qp:
                raise ValueError("all parts of a MixedCell need the same n_voigt and n_qp")
            if int(cell.n_el) != idx.size:
                raise ValueError(f"a part has {idx.size} elements but its cell n_el = {cell.n_el}")
        allidx = np.concatenate([idx for idx, _ in parts])
        self.n_el = int(allidx.size)
        if not np.array_equal(np.sort(allidx), np.arange(self.n_el)):
            raise ValueError("the parts of a MixedCell must cover every element 0 … n_el-1 exactly once")
        self.initial_strain = 0.0

    def _gather_points(self, arrays, lead):
        out = np.empty(lead + (self.n_el, self.n_qp))
        for (idx, _), a in zip(self.parts, arrays):
            out[..., idx, :] = a
        return out

    def set_isotropic(self, sigma0):
        strains = [cell.set_isotropic(sigma0) for _, cell in self.parts]
        vals = [float(cell.initial_strain) for _, cell in self.parts]
        strain = self._gather_points(strains, (self.n_voigt,))
        if all(v == vals[0] for v in vals):
            self.initial_strain = vals[0]
        else:
            w = np.array([idx.size for idx, _ in self.parts], dtype=float)
            self.initial_strain = float(np.dot(w, vals) / w.sum())
        return strain

    def integrate(self, strain):
        strain = np.asarray(strain, dtype=float)
        want = (self.n_voigt, self.n_el, self.n_qp)
        if strain.shape != want:
            raise ValueError(f"strain must have shape {want}, got {strain.shape}")
        nv = self.n_voigt
        stress = np.empty(want)
        D = np.empty((nv, nv, self.n_el, self.n_qp))
        for idx, cell in self.parts:
            s, Dp = cell.integrate(strain[:, idx])
            stress[:, idx] = s
            D[:, :, idx] = Dp
        return stress, D

    def commit(self):
        for _, cell in self.parts:
            cell.commit()

    def revert(self):
        for _, cell in self.parts:
            cell.revert()

    def fields(self, which="committed"):
        per = [cell.fields(which) for _, cell in self.parts]
        names = []
        for f in per:
            names += [k for k in f if k not in names]
        out = {}
        for name in names:
            ref = next(f[name] for f in per if name in f)
            ref = np.asarray(ref)
            lead = ref.shape[:-2]
            if ref.dtype == bool:
                a = np.zeros(lead + (self.n_el, self.n_qp), dtype=bool)
            elif np.issubdtype(ref.dtype, np.integer):
                a = np.zeros(lead + (self.n_el, self.n_qp), dtype=ref.dtype)
            else:
                a = np.full(lead + (self.n_el, self.n_qp), np.nan, dtype=np.result_type(ref.dtype, float))
            for (idx, _), f in zip(self.parts, per):
                if name in f:
                    v = np.asarray(f[name])
                    if v.shape[:-2] != lead:
                        raise ValueError(f"field {name!r}: parts disagree on its shape "
                                         f"({v.shape[:-2]} vs {lead})")
                    a[..., idx, :] = v
            out[name] = a
        return out

    def history(self, which="committed"):
        hs = [cell.history(which) for _, cell in self.parts]
        w = np.array([idx.size for idx, _ in self.parts], dtype=float)
        out = {}
        for k in dict.fromkeys(key for h in hs for key in h):
            vals = [h[k] for h in hs if k in h]
            ws = np.array([wi for wi, h in zip(w, hs) if k in h])
            rule = HISTORY_KEYS.get(k, "max")
            if rule == "sum":
                out[k] = sum(vals)
            elif rule == "mean":
                out[k] = float(np.dot(ws, vals) / ws.sum())
            else:
                out[k] = max(vals)
        return out
