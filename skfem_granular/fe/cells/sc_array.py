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
contact law are analytic (forward mode) in the compiled kernels and by complex
step in the numpy reference laws (both exact to round-off).

FE conventions at this module's boundary: tension positive, Voigt strain
[εxx, εyy, γxy] with engineering shear, stress [σxx, σyy, σxy]; units kgf/cm².
Results do not depend on the sphere radius R.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from skfem_granular.materials import Material, QUARTZ_1964, check_radius
from skfem_granular.contact import hertz
from skfem_granular.contact.law_registry import make_law
from skfem_granular.fe import voigt


@dataclass
class ElementState:
    """The state of every quadrature point: one structure, kept twice by
    :class:`ArrayElementMaterial` (committed and trial).

    A, B: the contact-law states of contact A (axis 1) and B (axis 2) of all
    n = n_el·n_qp points (None when the scene never shears); strain
    (3, n_el, n_qp): FE strain; stress_axes (3, n): σ11, σ22 (compression
    positive) and σ12 (law sign) in the array's axes; T (n,): the common
    tangential force; slip (n,): gross slip of the weak contact; open (2, n):
    open contacts A, B."""

    A: object
    B: object
    strain: np.ndarray
    stress_axes: np.ndarray
    T: np.ndarray
    slip: np.ndarray
    open: np.ndarray
    cap_excess: np.ndarray | None = None


def rotation(beta_deg):
    """Strain transformation Tε (…, 3, 3): ε_axes = Tε ε_global (engineering γ).
    Stress goes back as σ_global = Tεᵀ σ_axes, tangents as Tεᵀ D Tε.

    The 2-D case of :func:`skfem_granular.fe.voigt.strain_transform`, for the
    array's axes at β degrees counter-clockwise from x
    (:func:`skfem_granular.fe.voigt.rotation_2d`)."""
    return voigt.strain_transform(voigt.rotation_2d(beta_deg))


class ArrayElementMaterial:
    """sc-array material at every quadrature point of a mesh.

    Parameters
    ----------
    beta : (n_elements,) orientation of each element's array, degrees.
    n_qp : quadrature points per element.
    material : sphere material (default QUARTZ_1964).
    law : a registered law name (:mod:`skfem_granular.contact.law_registry`):
        "yield-cone" (default) or "mdr".  law_options: the law's constructor
        options, checked by the law (e.g. ``substeps`` — substeps of every
        load step, here default 1; yield-cone: ``capacity``, ``merge_tol``
        (bounded history); mdr: ``springs`` and ``grid_factor``, the spring
        grid covering normal forces up to grid_factor × the initial one,
        default 4).
    shear : False for a scene that never shears: no tangential histories are
        carried; σ12 follows the elastic series stiffness of the two contacts.

    ``cap_regularisation`` ε_c (attribute, default 0: the report's law): when
    > 0, a point in gross slip carries T = ±(f N_weak + ε_c k_el e) instead of
    ±f N_weak (the Coulomb cap of §7.2), e ≥ 0 the excess of 2Rγ12 over both contacts'
    displacements at the cap (cm) and k_el = (1/H0_A + 1/H0_B)⁻¹ the virgin
    series tangential stiffness (kgf/cm): sliding keeps a shear stiffness
    ε_c k_el.  The contact histories stay those of the exact cap; the stress
    excess relative to the cap is :meth:`cap_error`.  The Newton solver sets
    it only to retry a step that did not converge
    (:meth:`skfem_granular.fe.newton.Solver.newton`).

    The element talks to the law through its public series interface only
    (:meth:`~skfem_granular.contact.law.ContactLaw.series_state`,
    :meth:`~skfem_granular.contact.law.ContactLaw.series_shear`); the
    yield-cone and mdr laws answer with their compiled kernels.

    Implements the cell protocol :class:`skfem_granular.fe.cells.protocol.Cell`
    (2-D: ``n_voigt = 3``; ``initial_strain`` is NaN until
    :meth:`set_isotropic`).
    """

    n_voigt = 3
    initial_strain = float("nan")

    def __init__(self, beta, n_qp, material: Material = QUARTZ_1964, radius=1.0,
                 law="yield-cone", law_options=None, shear=True, root_tol=1e-12):
        self.beta = np.asarray(beta, dtype=float).ravel()
        self.n_el = self.beta.size
        self.n_qp = int(n_qp)
        self.material = material
        self.R = check_radius(radius)
        self.shear = bool(shear)
        self.root_tol = float(root_tol)
        # substeps of every load step: 1 unless the options say otherwise
        # (checked by the law, like every other option)
        opts = {"substeps": 1, **(law_options or {})}
        self.law = make_law(law, material=material, radius=self.R, **opts)
        self.Tr = np.repeat(rotation(self.beta)[:, None], self.n_qp, axis=1)  # (nel, nqp, 3, 3)
        self.n = self.n_el * self.n_qp
        self.area = 4.0 * self.R * self.R
        self.committed: ElementState | None = None
        self.trial: ElementState | None = None
        self._spare = None          # contact-state storage of a discarded state, reused
        self.last_root_iterations = 0
        self.root_iterations_total = 0
        self.cap_regularisation = 0.0

    # ------------------------------------------------------------- state
    def set_isotropic(self, sigma0):
        """Set the committed state exactly under isotropic compression σ0 > 0
        (kgf/cm²) in every element (no tangential history).  Returns the FE
        strain [εxx, εyy, γxy] (3, n_el, n_qp) of that state."""
        sigma0 = float(sigma0)
        if not (sigma0 > 0 and np.isfinite(sigma0)):
            raise ValueError(f"sigma0 must be > 0 (kgf/cm², compression), got {sigma0!r}")
        N0 = np.full(self.n, sigma0 * self.area)
        A = B = None
        if self.shear:
            A = self.law.series_state(self.n, N0)
            B = self.law.series_state(self.n, N0)
        e0 = float(hertz.approach(N0[0], self.material, self.R)) / (2 * self.R)
        strain = np.zeros((3, self.n_el, self.n_qp))
        strain[0] = -e0
        strain[1] = -e0
        self.initial_strain = -e0                 # FE εxx = εyy of the isotropic start
        self.committed = ElementState(
            A=A, B=B, strain=strain,
            stress_axes=np.stack([np.full(self.n, sigma0), np.full(self.n, sigma0), np.zeros(self.n)]),
            T=np.zeros(self.n), slip=np.zeros(self.n, dtype=bool), open=np.zeros((2, self.n), dtype=bool))
        self.trial = None
        return strain.copy()

    def commit(self):
        if self.trial is None:
            raise RuntimeError("commit() without a trial state: call integrate() first")
        old = self.committed
        self.committed = self.trial
        self.trial = None
        self._recycle(old)

    def revert(self):
        old, self.trial = self.trial, None
        self._recycle(old)

    def snapshot(self):
        """A copy of the committed state, for :meth:`restore` (the
        relaxation of a stick–slip event commits states it may have to
        throw away: :mod:`skfem_granular.fe.slip_events`)."""
        if self.committed is None:
            raise RuntimeError("snapshot() before the initial state (set_isotropic)")
        return copy.deepcopy(self.committed)

    def restore(self, snap):
        """Make a :meth:`snapshot` the committed state again (the trial is
        thrown away)."""
        self.trial = None
        self._spare = None
        self.committed = copy.deepcopy(snap)

    def _recycle(self, st):
        """Keep the contact-state storage of a discarded state for the next
        trial (a fresh allocation per Newton iteration costs page faults of
        the order of the kernel itself at 10^4 points)."""
        if st is not None and st.A is not None and st.A is not self.committed.A:
            self._spare = (st.A, st.B)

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
        R, area = self.R, self.area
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
        Dax = np.zeros((self.n, 3, 3))
        Dax[:, 0, 0] = kA * 2 * R / area
        Dax[:, 1, 1] = kB * 2 * R / area
        target = 2 * R * g12
        cap_excess = None                        # relative stress excess of a regularised cap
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
            # the storage of the trial this call replaces, or of a discarded state
            spare = (self.trial.A, self.trial.B) if self.trial is not None else self._spare
            self._spare = None
            res = self.law.series_shear(self.committed.A, self.committed.B, NA, NB, target,
                                        root_tol=self.root_tol, out=spare)
            T, sA, sB, slip = res.T, res.A, res.B, res.slip
            self.last_root_iterations = res.iterations
            self.root_iterations_total += res.iterations_total
            if self.cap_regularisation > 0.0 and res.excess_slip is not None:
                # regularised cap: T = ±(f N_weak + κ e), κ = ε_c × the virgin
                # series stiffness, e the excess slip (≥ 0; 0 off gross slip)
                kap = np.zeros(self.n)
                kap[slip] = self.cap_regularisation / (1.0 / hertz.tangential_stiffness(NA[slip], self.material, R)
                                                       + 1.0 / hertz.tangential_stiffness(NB[slip], self.material, R))
                sgn = np.sign(T)
                T = T + sgn * kap * res.excess_slip
                dTdt = res.dT_dtarget + kap
                cap_excess = np.where(slip, kap * res.excess_slip / np.maximum(np.abs(res.T), 1e-300), 0.0)
            else:
                dTdt = res.dT_dtarget
            Dax[:, 2, 2] = dTdt * 2 * R / area
            # dN/dε_FE = −k·2R (compression-positive law, tension-positive FE)
            Dax[:, 2, 0] = res.dT_dNA * (-kA * 2 * R) / area
            Dax[:, 2, 1] = res.dT_dNB * (-kB * 2 * R) / area
        sax = np.stack([NA / area, NB / area, T / area])       # law signs
        sfe = np.stack([-sax[0], -sax[1], sax[2]], axis=1)     # FE signs (n, 3)
        # Dax is already d(σ_FE)/d(ε_FE) in the array's axes: the normal
        # entries flip sign twice, the coupling used dN/dε_FE = −k·2R
        Tr = self.Tr.reshape(self.n, 3, 3)
        sg = np.einsum("nji,nj->ni", Tr, sfe)
        Dg = np.einsum("nki,nkl,nlj->nij", Tr, Dax, Tr)
        stress = np.moveaxis(sg.reshape(self.n_el, self.n_qp, 3), -1, 0)
        D = np.transpose(Dg.reshape(self.n_el, self.n_qp, 3, 3), (2, 3, 0, 1))
        self.trial = ElementState(A=sA, B=sB, strain=strain.copy(), stress_axes=sax, T=T, slip=slip,
                                  open=np.stack([openA, openB]), cap_excess=cap_excess)
        return stress, D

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
        sax = st.stress_axes
        sfe = np.stack([-sax[0], -sax[1], sax[2]], axis=1)
        sg = np.einsum("nji,nj->ni", self.Tr.reshape(-1, 3, 3), sfe)
        return dict(
            strain=np.array(st.strain, copy=True),
            stress=np.moveaxis(sg.reshape(*sh, 3), -1, 0),
            sigma11=sax[0].reshape(sh).copy(), sigma22=sax[1].reshape(sh).copy(),
            sigma12=sax[2].reshape(sh).copy(),
            N_A=(sax[0] * self.area).reshape(sh), N_B=(sax[1] * self.area).reshape(sh),
            T=(sax[2] * self.area).reshape(sh),
            slip=st.slip.reshape(sh).copy(), open_A=st.open[0].reshape(sh).copy(),
            open_B=st.open[1].reshape(sh).copy(),
        )

    def cap_error(self, which="committed"):
        """Error of the regularised Coulomb cap in the committed (or trial)
        state: the largest ε_c k_el e / (f N_weak) over the points in gross
        slip (dimensionless, relative to the cap); 0 for a state integrated
        with the exact cap (``cap_regularisation`` = 0)."""
        st = self.committed if which == "committed" else self.trial
        if st is None or st.cap_excess is None:
            return 0.0
        return float(st.cap_excess.max(initial=0.0))

    def history(self, which="committed"):
        """The tangential history of the state: groups per contact (largest,
        mean), merges so far and the merge error — the sum of a contact's
        merge errors (relative, in δ), largest over the contacts — for laws
        that bound their history (yield-cone); zeros otherwise."""
        st = self.committed if which == "committed" else self.trial
        out = dict(groups_max=0, groups_mean=0.0, merges=0, merge_error=0.0, merge_error_single=0.0)
        if st is None or st.A is None or not hasattr(st.A, "history"):
            return out
        hA, hB = st.A.history(), st.B.history()
        g = np.concatenate([hA["groups"], hB["groups"]])
        out.update(groups_max=int(g.max(initial=0)), groups_mean=float(g.mean()) if g.size else 0.0,
                   merges=int(hA["merges"].sum() + hB["merges"].sum()),
                   merge_error=float(max(hA["merge_error"].max(initial=0), hB["merge_error"].max(initial=0))),
                   merge_error_single=float(max(hA["merge_error_single"].max(initial=0),
                                                hB["merge_error_single"].max(initial=0))))
        return out
