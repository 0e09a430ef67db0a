"""The element material: a simple cubic array of spheres per finite element
(report §7.2, Eqs. 18–21, 62–63; Appendix C, subroutine UMAT).

Every quadrature point of the mesh holds one sc array rotated by β (degrees,
from the global x axis to the array's axis 1, counter-clockwise).  In the
array's axes (1, 2), with compression positive inside the law:

* contact A along axis 1 carries N_A = 4R² σ11, approach α_A = 2R ε11;
* contact B along axis 2 carries N_B = 4R² σ22, approach α_B = 2R ε22;
  both Hertz (path independent) and never tensile: a contact whose approach
  would turn negative is open and carries no force and no shear;
* one tangential force T = 4R² σ12 common to both contacts, found from
  δ_A(T) + δ_B(T) = 2R γ12 (the report bisects for T, up to 500 steps; here a
  safeguarded Newton iteration on a bracket, to 1e-12 relative);
* out-of-plane stress 0 (a monolayer of spheres).

The state of both contacts at every point (their yield-cone histories) is kept
twice: committed and trial.  :meth:`integrate` computes a trial from the
committed state and the total strain; :meth:`commit` accepts it;
:meth:`revert` throws it away — a failed Newton iteration or a cut step never
touches committed history (MFront/MGIS discipline).

The consistent tangent includes the coupling of σ12 to ε11 and ε22 through the
normal forces, dT = (2R dγ12 − ∂δ_A/∂N_A dN_A − ∂δ_B/∂N_B dN_B)/(∂δ_A/∂T + ∂δ_B/∂T),
and in gross slip of the weak contact dσ12 = ±f dσ_weak.  Derivatives of the
contact law are taken by complex step (exact to round-off).

FE conventions at this module's boundary: tension positive, Voigt strain
[εxx, εyy, γxy] with engineering shear, stress [σxx, σyy, σxy]; units kgf/cm².
Results do not depend on the sphere radius R.
"""
from __future__ import annotations

import numpy as np

from .materials import Material, QUARTZ_1964, check_radius
from .contact import hertz
from .contact.yield_cone import YieldConeLaw, pad_groups
from .contact.mdr import MDRLaw

_H = 1e-30  # complex step


def _real_state(s):
    """A copy of a contact state with the real part of every array."""
    out = s.copy()
    for k in out.__slots__:
        v = getattr(out, k)
        if np.iscomplexobj(v):
            setattr(out, k, np.real(v).copy())
    return out


_pad = pad_groups


def _put(dst, idx, src):
    """dst[idx] = src (all fields), growing storage as needed."""
    G = max(getattr(dst, "capacity", 0), getattr(src, "capacity", 0))
    _pad(dst, G)
    _pad(src, G)
    for k in dst.__slots__:
        getattr(dst, k)[idx] = getattr(src, k)


def _merge(dst, src, idx):
    """A copy of dst with the contacts idx taken from src (same n)."""
    out = dst.copy()
    G = max(getattr(out, "capacity", 0), getattr(src, "capacity", 0))
    _pad(out, G)
    src = _pad(src.copy(), G)
    for k in out.__slots__:
        getattr(out, k)[idx] = getattr(src, k)[idx]
    return out


def rotation(beta_deg):
    """Strain transformation Tε (…, 3, 3): ε_axes = Tε ε_global (engineering γ).
    Stress goes back as σ_global = Tεᵀ σ_axes, tangents as Tεᵀ D Tε."""
    b = np.deg2rad(np.asarray(beta_deg, dtype=float))
    c, s = np.cos(b), np.sin(b)
    T = np.empty(b.shape + (3, 3))
    T[..., 0, 0] = c * c
    T[..., 0, 1] = s * s
    T[..., 0, 2] = c * s
    T[..., 1, 0] = s * s
    T[..., 1, 1] = c * c
    T[..., 1, 2] = -c * s
    T[..., 2, 0] = -2 * c * s
    T[..., 2, 1] = 2 * c * s
    T[..., 2, 2] = c * c - s * s
    return T


class ArrayElementMaterial:
    """sc-array material at every quadrature point of a mesh.

    Parameters
    ----------
    beta : (n_elements,) orientation of each element's array, degrees.
    n_qp : quadrature points per element.
    material : sphere material (default QUARTZ_1964).
    law : "yield-cone" (default) or "mdr".  law_options: passed to the law
        (e.g. ``substeps`` — substeps of every load step, default 1; mdr:
        ``springs`` and ``grid_factor``, the spring grid covering normal
        forces up to grid_factor × the initial one, default 4).
    shear : False for a scene that never shears: no tangential histories are
        carried; σ12 follows the elastic series stiffness of the two contacts.
    """

    def __init__(self, beta, n_qp, material: Material = QUARTZ_1964, radius=1.0,
                 law="yield-cone", law_options=None, shear=True, root_tol=1e-12):
        self.beta = np.asarray(beta, dtype=float).ravel()
        self.n_el = self.beta.size
        self.n_qp = int(n_qp)
        self.material = material
        self.R = check_radius(radius)
        self.shear = bool(shear)
        self.root_tol = float(root_tol)
        opts = dict(law_options or {})
        self.substeps = int(opts.pop("substeps", 1))
        if self.substeps < 1:
            raise ValueError(f"contact.substeps must be an integer >= 1, got {self.substeps}")
        self.grid_factor = float(opts.pop("grid_factor", 4.0))
        if law == "yield-cone":
            self.law = YieldConeLaw(material=material, radius=self.R, substeps=self.substeps, **opts)
        elif law == "mdr":
            if not self.grid_factor >= 1.0:
                raise ValueError(f"contact.grid_factor must be >= 1, got {self.grid_factor!r}")
            self.law = MDRLaw(material=material, radius=self.R, substeps=self.substeps, **opts)
        else:
            raise ValueError(f"contact.law must be 'yield-cone' or 'mdr', got {law!r}")
        self.lawname = law
        self.Tr = np.repeat(rotation(self.beta)[:, None], self.n_qp, axis=1)  # (nel, nqp, 3, 3)
        self.n = self.n_el * self.n_qp
        self.area = 4.0 * self.R * self.R
        self.committed = None
        self.trial = None

    # ------------------------------------------------------------- state
    def set_isotropic(self, sigma0):
        """Set the committed state exactly under isotropic compression σ0 > 0
        (kgf/cm²) in every element (no tangential history).  Returns the FE
        strain [εxx, εyy, γxy] (3, n_el, n_qp) of that state."""
        sigma0 = float(sigma0)
        if not (sigma0 > 0 and np.isfinite(sigma0)):
            raise ValueError(f"sigma0 must be > 0 (kgf/cm², compression), got {sigma0!r}")
        N0 = np.full(self.n, sigma0 * self.area)
        A = self._initial(N0)
        B = self._initial(N0)
        e0 = float(hertz.approach(N0[0], self.material, self.R)) / (2 * self.R)
        self.committed = dict(A=A, B=B, strain=np.zeros((3, self.n_el, self.n_qp)))
        self.committed["strain"][0] = -e0
        self.committed["strain"][1] = -e0
        self.initial_strain = -e0                 # FE εxx = εyy of the isotropic start
        self.committed["stress_axes"] = np.stack([np.full(self.n, sigma0), np.full(self.n, sigma0),
                                                  np.zeros(self.n)])
        self.committed["T"] = np.zeros(self.n)
        self.committed["slip"] = np.zeros(self.n, dtype=bool)
        self.committed["open"] = np.zeros((2, self.n), dtype=bool)
        self.trial = None
        return self.committed["strain"].copy()

    def _initial(self, N0):
        if self.lawname == "mdr":
            return self.law.initial_state(self.n, N0, N_max=self.grid_factor * N0)
        return self.law.initial_state(self.n, N0)

    def commit(self):
        if self.trial is None:
            raise RuntimeError("commit() without a trial state: call integrate() first")
        self.committed = self.trial
        self.trial = None

    def revert(self):
        self.trial = None

    # ----------------------------------------------------- contact maps
    def _leg(self, s, N1, T1):
        """Force map from state s to (N1, T1) (n,); complex-safe for yield-cone."""
        N0 = s.N
        T0 = s.T[:, 0]
        k = self.substeps
        law = self.law
        for j in range(1, k + 1):
            w = j / k
            Tj = T0 + w * (T1 - T0)
            s = law._force_substep(s, N0 + w * (N1 - N0), np.stack([Tj, 0.0 * Tj], axis=1))
        return s

    def _delta_and_compliance(self, s, N1, T1):
        """δ(T1) and ∂δ/∂T at fixed N1 (complex step), and the new state."""
        if self.lawname == "mdr":
            s1 = self._leg(s, N1, T1)
            J = self._mdr_dT(s, s1, "delta")
            return s1.delta[:, 0], 1.0 / np.where(J > 0, J, 1e-300), s1
        sc = self._leg(s, N1 + 0j, T1 + 1j * _H)
        return np.real(sc.delta[:, 0]), np.imag(sc.delta[:, 0]) / _H, sc

    def _mdr_dT(self, s0, s1, wrt):
        """∂T/∂δ or ∂T/∂α of the mdr displacement substep s0 → s1 (complex step)."""
        a = s1.alpha.astype(complex)
        d = s1.delta.astype(complex)
        if wrt == "delta":
            d[:, 0] += 1j * _H
        else:
            a = a + 1j * _H
        sc = self.law._displacement_substep(s0, a, d)
        return np.imag(sc.T[:, 0]) / _H

    def _dDelta_dN(self, s, N1, T1):
        if self.lawname == "mdr":
            s1 = self._leg(s, N1, T1)
            dTdd = self._mdr_dT(s, s1, "delta")
            dTda = self._mdr_dT(s, s1, "alpha")
            k = hertz.stiffness(s1.alpha, self.material, self.R)
            return -dTda / np.where(dTdd > 0, dTdd, 1e-300) / np.where(k > 0, k, 1.0)
        sc = self._leg(s, N1 + 1j * _H, T1 + 0j)
        return np.imag(sc.delta[:, 0]) / _H

    def _weak_in_gross_slip(self, s_g, w, N_w, sgn_w, delta_w):
        """State of weak contacts w in gross slip at T = ±f N_w carrying δ_w."""
        f = self.material.friction
        sub = s_g.take(w)
        if self.lawname == "mdr":
            d = np.stack([delta_w, np.zeros(w.size)], axis=1)
            return self.law._displacement_substep(sub, sub.alpha, d)
        e = np.stack([sgn_w, np.zeros(w.size)], axis=1)
        sub = self.law._set_gross_slip(sub, np.ones(w.size, dtype=bool), N_w, f * N_w, e, np.zeros((w.size, 2)))
        sub.delta[:, 0] = delta_w
        sub.delta[:, 1] = 0.0
        return sub

    # ----------------------------------------------------------- integrate
    def integrate(self, strain):
        """Stress and consistent tangent for total FE strain (3, n_el, n_qp).

        Returns (stress (3, n_el, n_qp), D (3, 3, n_el, n_qp)) in global
        axes, tension positive; stores the trial state."""
        if self.committed is None:
            raise RuntimeError("set the initial state first (set_isotropic)")
        strain = np.asarray(strain, dtype=float)
        if strain.shape != (3, self.n_el, self.n_qp):
            raise ValueError(f"strain must have shape (3, {self.n_el}, {self.n_qp}), got {strain.shape}")
        R, area, f = self.R, self.area, self.material.friction
        eg = np.moveaxis(strain, 0, -1)                       # (nel, nqp, 3)
        ea = np.einsum("eqij,eqj->eqi", self.Tr, eg).reshape(self.n, 3)
        e11 = -ea[:, 0]
        e22 = -ea[:, 1]
        g12 = ea[:, 2]
        aA, aB = 2 * R * e11, 2 * R * e22
        NA = hertz.force(aA, self.material, R)
        NB = hertz.force(aB, self.material, R)
        kA = hertz.stiffness(aA, self.material, R)
        kB = hertz.stiffness(aB, self.material, R)
        openA, openB = NA <= 0, NB <= 0
        cA0 = self.committed["A"]
        cB0 = self.committed["B"]
        Dax = np.zeros((self.n, 3, 3))
        Dax[:, 0, 0] = kA * 2 * R / area
        Dax[:, 1, 1] = kB * 2 * R / area
        target = 2 * R * g12
        if not self.shear:
            H0A = hertz.tangential_stiffness(NA, self.material, R)
            H0B = hertz.tangential_stiffness(NB, self.material, R)
            comp = np.where(openA | openB, np.inf, 1.0 / np.where(openA, 1, H0A) + 1.0 / np.where(openB, 1, H0B))
            Gs = 2 * R / area / comp
            T = Gs * area * g12
            Dax[:, 2, 2] = Gs
            slip = np.zeros(self.n, dtype=bool)
            sA = sB = None                       # no tangential histories
        else:
            T, sA, sB, slip, dTdg, dTdNA, dTdNB = self._solve_shear(cA0, cB0, NA, NB, target, openA, openB)
            Dax[:, 2, 2] = dTdg * 2 * R / area
            # dN/dε_FE = −k·2R (compression-positive law, tension-positive FE)
            Dax[:, 2, 0] = dTdNA * (-kA * 2 * R) / area
            Dax[:, 2, 1] = dTdNB * (-kB * 2 * R) / area
        sax = np.stack([NA / area, NB / area, T / area])       # law signs
        sfe = np.stack([-sax[0], -sax[1], sax[2]], axis=1)     # FE signs (n, 3)
        # Dax is already d(σ_FE)/d(ε_FE) in the array's axes: the normal
        # entries flip sign twice, the coupling used dN/dε_FE = −k·2R
        Tr = self.Tr.reshape(self.n, 3, 3)
        sg = np.einsum("nji,nj->ni", Tr, sfe)
        Dg = np.einsum("nki,nkl,nlj->nij", Tr, Dax, Tr)
        stress = np.moveaxis(sg.reshape(self.n_el, self.n_qp, 3), -1, 0)
        D = np.transpose(Dg.reshape(self.n_el, self.n_qp, 3, 3), (2, 3, 0, 1))
        self.trial = dict(A=sA, B=sB, strain=strain.copy(), stress_axes=sax, T=T, slip=slip,
                          open=np.stack([openA, openB]))
        return stress, D

    def _solve_shear(self, cA, cB, NA, NB, target, openA, openB):
        """Common tangential force of the two contacts: vectorised
        safeguarded Newton on [−f N_weak, f N_weak]."""
        f = self.material.friction
        n = self.n
        anyopen = openA | openB
        Nweak = np.minimum(NA, NB)
        Tmax = f * Nweak * (1.0 - 1e-12)
        NAs = np.where(openA, 0.0, NA)
        NBs = np.where(openB, 0.0, NB)
        # Safeguarded Newton on the bracket [−Tmax, Tmax] (g increasing in T),
        # warm-started from the committed force.  A bracket end is evaluated
        # only when Newton wants to leave the bracket: g(±Tmax) of the wrong
        # sign there means gross slip of the weak contact.  Inside, a step
        # that leaves [lo, hi] is replaced by the regula falsi point (Illinois).
        act = ~anyopen
        lo = np.where(act, -Tmax, 0.0)
        hi = np.where(act, Tmax, 0.0)
        glo = np.full(n, np.nan)
        ghi = np.full(n, np.nan)
        known_lo = np.zeros(n, dtype=bool)
        known_hi = np.zeros(n, dtype=bool)
        slip_pos = np.zeros(n, dtype=bool)
        slip_neg = np.zeros(n, dtype=bool)
        Tc = np.real(cA.T[:, 0])
        T = np.where(act, np.clip(Tc, -Tmax * (1 - 1e-9), Tmax * (1 - 1e-9)), 0.0)
        conv = ~act
        scale = np.maximum(Tmax, 1e-300)
        side = np.zeros(n, dtype=int)
        self.last_root_iterations = 0

        def g_at(Tv):
            return (np.real(self._leg(cA, NAs, Tv).delta[:, 0]) + np.real(self._leg(cB, NBs, Tv).delta[:, 0])
                    - target)

        for it in range(200):
            if np.all(conv):
                break
            dA, cAa, _ = self._delta_and_compliance(cA, NAs, T)
            dB, cBb, _ = self._delta_and_compliance(cB, NBs, T)
            g = dA + dB - target
            c = cAa + cBb
            live = ~conv
            left = live & (g < 0)
            right = live & (g > 0)
            # Illinois: halve the stale end's g when the same end moves twice
            ghi = np.where(left & (side == -1) & known_hi, 0.5 * ghi, ghi)
            glo = np.where(right & (side == 1) & known_lo, 0.5 * glo, glo)
            lo = np.where(left, T, lo)
            glo = np.where(left, g, glo)
            known_lo = known_lo | left
            hi = np.where(right, T, hi)
            ghi = np.where(right, g, ghi)
            known_hi = known_hi | right
            side = np.where(left, -1, np.where(right, 1, side))
            Tn = T - g / np.where(c > 0, c, 1.0)
            # ends not yet evaluated that Newton wants to pass
            for end, sgn_end in ((Tmax, 1.0), (-Tmax, -1.0)):
                known = known_hi if sgn_end > 0 else known_lo
                want = live & ~known & ((Tn >= end) if sgn_end > 0 else (Tn <= end))
                if np.any(want):
                    ge = g_at(np.where(want, end, T))
                    if sgn_end > 0:
                        sl = want & (ge <= 0)
                        slip_pos |= sl
                        ghi = np.where(want & ~sl, ge, ghi)
                        known_hi = known_hi | want
                    else:
                        sl = want & (ge >= 0)
                        slip_neg |= sl
                        glo = np.where(want & ~sl, ge, glo)
                        known_lo = known_lo | want
                    conv = conv | sl
            live = ~conv
            bad = (Tn <= lo) | (Tn >= hi) | ~(c > 0)
            both = known_lo & known_hi
            rf = np.where(both, lo + (hi - lo) * (-glo) / np.where(both & (ghi - glo != 0), ghi - glo, 1.0),
                          0.5 * (lo + hi))
            Tn = np.where(bad, rf, Tn)
            done = (np.abs(Tn - T) <= self.root_tol * scale) | (g == 0) | (hi - lo <= self.root_tol * scale)
            T = np.where(live, Tn, T)
            conv = conv | (live & done)
            self.last_root_iterations = it + 1
        act = ~(slip_pos | slip_neg | anyopen)
        T = np.where(act, T, 0.0)
        # final states and derivatives at the converged T
        dA, cAa, sA = self._delta_and_compliance(cA, NAs, T)
        dB, cBb, sB = self._delta_and_compliance(cB, NBs, T)
        sA, sB = _real_state(sA), _real_state(sB)
        dAdN = self._dDelta_dN(cA, NAs, T)
        dBdN = self._dDelta_dN(cB, NBs, T)
        c = cAa + cBb
        dTdg = np.where(act, 1.0 / np.where(act, c, 1.0), 0.0)
        dTdNA = np.where(act, -dAdN / np.where(act, c, 1.0), 0.0)
        dTdNB = np.where(act, -dBdN / np.where(act, c, 1.0), 0.0)
        # gross slip of the weak contact: T = ±f N_weak; the strong contact
        # sits at that force, the weak one takes the rest of 2Rγ12
        gs = (slip_pos | slip_neg) & ~anyopen
        sgn = np.where(slip_pos, 1.0, -1.0)
        weakA = NA <= NB
        if np.any(gs):
            Tg = sgn * Tmax
            T = np.where(gs, sgn * f * Nweak, T)
            dAg, _, sAg = self._delta_and_compliance(cA, NAs, np.where(gs, Tg, 0.0))
            dBg, _, sBg = self._delta_and_compliance(cB, NBs, np.where(gs, Tg, 0.0))
            sAg, sBg = _real_state(sAg), _real_state(sBg)
            for weak_mask, s_g, d_other in ((gs & weakA, sAg, dBg), (gs & ~weakA, sBg, dAg)):
                w = np.flatnonzero(weak_mask)
                if w.size:
                    N_w = np.where(weakA, NA, NB)[w]
                    sub = self._weak_in_gross_slip(s_g, w, N_w, sgn[w], target[w] - d_other[w])
                    _put(s_g, w, sub)
            sA = _merge(sA, sAg, np.flatnonzero(gs))
            sB = _merge(sB, sBg, np.flatnonzero(gs))
            dTdg = np.where(gs, 0.0, dTdg)
            dTdNA = np.where(gs & weakA, sgn * f, np.where(gs, 0.0, dTdNA))
            dTdNB = np.where(gs & ~weakA, sgn * f, np.where(gs, 0.0, dTdNB))
        # open contacts: no shear; the open one follows the kinematics
        if np.any(anyopen):
            T = np.where(anyopen, 0.0, T)
            sA.delta[:, 0] = np.where(openA, target - sB.delta[:, 0], sA.delta[:, 0])
            sB.delta[:, 0] = np.where(openB & ~openA, target - sA.delta[:, 0], sB.delta[:, 0])
            dTdg = np.where(anyopen, 0.0, dTdg)
            dTdNA = np.where(anyopen, 0.0, dTdNA)
            dTdNB = np.where(anyopen, 0.0, dTdNB)
        return T, sA, sB, gs, dTdg, dTdNA, dTdNB

    # -------------------------------------------------------- accessor
    def fields(self, which="committed"):
        """The one accessor of the element state: per-point arrays of the
        committed (or ``which="trial"``) state, every one shaped
        (n_el, n_qp) unless stated.

        strain (3, n_el, n_qp): FE strain [εxx, εyy, γxy] (tension positive);
        stress (3, n_el, n_qp): global FE stress [σxx, σyy, σxy] (kgf/cm²,
        tension positive); sigma11, sigma22: element-axis normal stresses,
        compression positive; sigma12: element-axis shear in the law's sign
        (T/4R²); N_A, N_B, T: contact forces (kgf); slip (gross slip of the
        weak contact), open_A, open_B: flags."""
        st = self.committed if which == "committed" else self.trial
        if st is None:
            raise RuntimeError(f"no {which} state (set_isotropic / integrate first)")
        sh = (self.n_el, self.n_qp)
        sax = st["stress_axes"]
        sfe = np.stack([-sax[0], -sax[1], sax[2]], axis=1)
        sg = np.einsum("nji,nj->ni", self.Tr.reshape(-1, 3, 3), sfe)
        return dict(
            strain=np.array(st["strain"], copy=True),
            stress=np.moveaxis(sg.reshape(*sh, 3), -1, 0),
            sigma11=sax[0].reshape(sh).copy(), sigma22=sax[1].reshape(sh).copy(),
            sigma12=sax[2].reshape(sh).copy(),
            N_A=(sax[0] * self.area).reshape(sh), N_B=(sax[1] * self.area).reshape(sh),
            T=(sax[2] * self.area).reshape(sh),
            slip=st["slip"].reshape(sh).copy(), open_A=st["open"][0].reshape(sh).copy(),
            open_B=st["open"][1].reshape(sh).copy(),
        )

    state_fields = fields
