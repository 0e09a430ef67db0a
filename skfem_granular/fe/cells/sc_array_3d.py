"""The 3-D element material: a simple cubic array of spheres per element
(report §5.1, Eqs. 18–21; the 3-D extension of the element of §7.2,
Eqs. 62–63 and Appendix C, subroutine UMAT).

Every quadrature point holds one sc array whose axes (1, 2, 3) are the rows
of a per-element rotation matrix Q (global components).  In the array's
axes, compression positive inside the law, sphere radius R, A = 4R²:

* contact i (normal e_i, i = 1, 2, 3) carries the Hertz normal force
  N_i = A σ_ii at the approach α_i = 2R ε_ii (explicit, path independent,
  never tensile: N_i ≤ 0 is an open contact with no force and no shear);
* the three shears τ = (σ12, σ13, σ23) load the contacts with tangential
  2-vectors T_i = A P_i τ:  T₁ = A(σ12, σ13) (along e2, e3),
  T₂ = A(σ12, σ23) (along e1, e3), T₃ = A(σ13, σ23) (along e1, e2);
* the relative tangential displacements δ_i (2-vectors in the same
  components) satisfy the three compatibility equations (engineering γ)

      2Rγ12 = δ₁·e₂ + δ₂·e₁,   2Rγ13 = δ₁·e₃ + δ₃·e₁,   2Rγ23 = δ₂·e₃ + δ₃·e₂,

  i.e. Σ_i P_iᵀ δ_i = 2R γ, the 3-D form of δ_A + δ_B = 2Rγ12 (Eq. 63).
  With γ13 = γ23 = 0 and no history out of the (1, 2) plane, σ13 = σ23 = 0
  and σ12 is the 2-D element's series of contacts 1, 2.

Every contact follows the yield-cone law (report Eqs. 9–17) along a straight
force leg from its committed state to T_i (one leg per load step, in the
law's substeps); its history makes ∂δ_i/∂T_i a full 2 × 2 matrix, so the three
shears couple.

The point problem (per quadrature point, vectorised over points)
-----------------------------------------------------------------
The admissible set is the intersection of three cylinders in τ space,
|P_i τ| ≤ f σ_ii (the Coulomb cone |T_i| ≤ f N_i, Eq. 9).  A contact on its
cylinder slides: T_i = f N_i n_i with n_i = P_iτ/|P_iτ|, and it takes the
extra displacement λ_i n_i along the slip direction (associated slip in the
tangential plane, λ_i ≥ 0).  This is a multi-surface return map in τ space
with the sliding contacts as the active set S (Simo & Hughes):

    R(τ, λ) = Σ_i P_iᵀ [δ_i + λ_i n_i] − 2Rγ = 0,
    φ_i(τ) = A|P_iτ| − ρ f N_i = 0            (i ∈ S),
    λ_i ≥ λ_min,i,  |P_iτ| ≤ ρ_b f σ_ii (i ∉ S)   (complementarity),

with δ_i the law's end displacement of the leg to T_i = A P_iτ (i ∉ S) or
to ρ f N_i n_i (i ∈ S: δ_i depends on τ through the direction n_i only),
ρ = 1 − 2·10⁻¹³ (the failure circle approached from inside, as in the 2-D
element).  Contacts outside S stay inside |T_i| ≤ ρ_b f N_i, ρ_b = 1 − 10⁻⁶:
closer to the failure circle the complex-step derivatives through the
law's closed forms lose their accuracy (a huge compliance density times a
vanishing drag: relative error ~1e-4 at 10⁻⁷ fN).  The thin band between is
modelled as on the limit: T_i = ρ f N_i n_i with λ_min,i = −(δ_i(ρ) −
δ_i(ρ_b))·n_i ≤ 0, so the displacement is continuous and the force is off
by at most 10⁻⁶ fN there; gross slip (the ``slip`` flag, the gross-slip
state of the law) is λ_i > 0, so the threshold of first sliding is exact.
The derivatives of a contact in S (along n_i and in N_i) are central
differences of its legs (steps 10⁻⁵), smooth there.

Newton's method on (τ, λ_S): exact Jacobian (∂δ_i/∂T_i, ∂δ_i/∂N_i of the
law's leg by complex step), a trust region on τ, an admissibility guard (a
step is shortened so that the contacts outside S stay inside their cap; one
on its cap that steps along it is projected back), backtracking of steps
that do not reduce the compatibility residual, and active-set updates: a
contact on its cap whose step points out joins S (weakest first, if its slip
column P_iᵀn_i is independent of S's); a dependent one in series with a
contact of S along one shear (e.g. contacts 1 and 2 at equal N in simple
shear γ12: their cylinders coincide) is *tied* to it, slides with the same
λ and does not add a constraint; a contact whose λ (with its tied partners')
falls below λ_min leaves S and may not rejoin in the next iteration.
Converged when the step is below ``tol`` (relative to f·max σ_ii and to the
contacts' elastic slip fN/H0) with an unchanged set, or at the round-off
floor.  An open contact fixes its two shears to zero and drops the two
compatibility equations it enters (its δ takes the kinematics, as in the
2-D element).

Ties: of two contacts in series the weaker (smaller N) is the one in S and
the stronger is tied to it (its cylinder is then implied); when N changes
in a step so that a tied contact becomes the weaker, the two swap.  A
contact whose two shears are both fixed by open contacts carries no shear
and starts a step outside S.

Fallbacks (points where Newton does not converge in ``max_iterations`` = 30:
0.2–1.2 % of random mixed-shear increments of 0.1–4 γ_t from random
histories, mostly Newton cycling with a contact a hair inside its cap,
where the law's compliance is unbounded, and active-set cycling; with
them no point of that benchmark, benchmarks/cell3d_robustness.py, fails):

1. the point is solved again with a wider band, 1 − ρ_band = 10⁻⁴ and
   10⁻³ (``WIDE_BANDS``, the narrower kept if both converge; ~90 % of the
   failing points end here): a contact within the band of its limit is
   modelled on it (T = ρ f N n, displacement continuous), so its force is
   off by at most 10⁻⁴ (10⁻³) fN; the first sliding threshold stays exact;
2. a point still failing is solved in sub-increments of its step, sized by
   bisection (down to 2^−max_subdivisions of the step).  A sub-increment is
   a load step of the law along the proportional strain path from the
   committed strain to the target, e(s) = e0 + s (e1 − e0) (the FE step's
   own path): every contact follows one straight force leg per
   sub-increment instead of one per step.  The law is path dependent, so
   the result depends on the partition: it converges to the continuous
   strain path's as the sub-increments shrink (first order; on random
   0.3 γ_t steps the single step differs from the K = 16 partition by up
   to 8 % fσ, median 0.2 %), i.e. the sub-incremented point is the more
   accurate one.  Its tangent is the consistent tangent of the last
   sub-increment (from the state at its start), not the derivative of the
   whole partitioned step;
3. within a load step (from a commit, revert or set_isotropic to the next)
   a point keeps the widest band and the sub-increments it has needed at
   any iterate of the step (``step_band``, ``step_subdivided``): its stress
   is one continuous function of its strain over the Newton iterates of the
   step.  Without this, a point that converges plainly at one iterate and
   only in sub-increments at the next jumps between two partitions of its
   path (up to 8 % fσ above): the Newton residual of a random 10³ box near
   failure then stopped falling at 2–6·10⁻⁸ of the load (tol 10⁻⁸), the
   plain/sub-incremented count flipping 0 ↔ 1 from iterate to iterate;
4. a point whose plain and widened-band solves fail (in a step or in a
   sub-increment) but whose plain solve passed through an iterate of
   backward error ≤ ``BACKWARD_TOL`` = 10⁻⁵ is taken at that iterate: its
   compatibility residual is at most 10⁻⁵ of the elastic slip fN/H0 (and
   its Coulomb rows at most 10⁻⁵ fN), i.e. its stress is the law's exact
   response to a strain within ~10⁻⁵ γ_t of the one asked (force error of
   that order: between the default band's 10⁻⁶ fN and the first wide
   band's 10⁻⁴ fN); ``backward_total`` counts them.  It is for the steep
   band below, where Newton cycles around a root it cannot reach.
   ``BACKWARD_TOL`` = 0 switches Fallbacks 4 (and 5) off;
5. a point that still fails at the smallest sub-increment is given that
   sub-increment once more, and is then taken at a band b's iterate
   (10⁻⁴, 10⁻³: its own band, or a wide band tried for it) of smallest
   backward error if that is ≤ b, at this and at its later sub-increments
   of the step.  A backward error e (of the elastic slip) is a force
   error ≤ e fN, the law's tangential stiffness being at most the virgin
   H0, so the point's force is within 2b fN, the class of its band.  It is
   for a contact on a band's edge whose solve cycles between joining S
   (the band's force ρ f N, above the edge's ρ_b f N: a jump of b fN) and
   leaving it (a point of a random 8³ box near its peak under strain
   control: residual 5·10⁻⁸ cm inside, 2.6·10⁻³ in S, period 9; best
   backward error 1.1·10⁻⁴ at the band 10⁻³, growing along its
   sub-increments).  Only a point that would otherwise fail gets it:
   taking every point within its band at once, instead of in
   sub-increments, moved a random 6³ box's stress-controlled limit from
   1.6513 to a false limit at 1.6044 σ0, where the global Newton stalled
   at 7.8·10⁻⁸ (docs/cost3d.md).

The counters ``last_failed_plain`` (points solved with a fallback, kept or
new), ``last_widened``, ``last_subdivided`` and ``last_subincrements`` of
the last integrate (and ``backward_total``) report their use; a point
that fails at the smallest sub-increment raises RuntimeError.

The error the fallbacks leave, stated to the Newton solver
(:meth:`ArrayElementMaterial3D.stress_error`, an optional member of the cell
protocol): a point taken at an iterate of backward error e (Fallbacks 4, 5;
its ``err``, the largest over its sub-increments) has its contact forces
off by at most e f N, and a contact on the edge of its band b (in S without
gross slip, or outside S within 2b f N of its cap) can move by b f N as it
joins or leaves S.  Neither is a smooth function of the strain, so the
global residual stops falling near the force error they carry (a random 4³
box under strain control: at 3·10⁻⁸–10⁻⁶ of the load, with one to a few
points at a backward error in every iterate); the solver converges there
within the stated bound (:data:`skfem_granular.fe.newton.FLOOR_MAX`).

The steep band (docs/cost3d.md): a contact whose force turns at nearly
constant |T| moves almost tangentially to the top group of circles of its
law (a family through the current force); the law's displacement then
changes steeply across a band of order |u|²/(2K) in force (u the move, K
the circles' radius), and the point's Newton overshoots it from either
side, its residual cycling at about 10⁻⁶ of the elastic slip; the band
narrows with the move, so sub-increments alone do not help.  Before
Fallback 4 such a point failed at the smallest sub-increment.

Strain range: a strain component beyond ``STRAIN_RANGE`` = 0.1 at any point
raises RuntimeError before any solve.  The model keeps the arrays' geometry
(small strain), so such a strain is outside it; FE iterates of 10⁸–10¹¹
(a Newton step on the near singular tangent of a stress-controlled step
past the limit load) were solved in sub-increments before, often "with
success", at about 1 s per point each, and then refused by the line
search.  Newton's line search halves a refused iterate (fe/newton.py).

Consistent tangent: with x = (τ, λ_S) and the converged Jacobian J = ∂(R, φ)/∂x,
dx = J⁻¹ (2R dγ − ∂(R, φ)/∂N dN), dN_i = −k_i 2R dε_ii (FE signs): the
6 × 6 tangent has the Hertz diagonal k_i 2R/A, dτ/dγ = 2R (J⁻¹)_ττ and the
coupling dτ/dε_ii; in gross slip it is the reduced system of the same
equations.  Without slip J = A Σ_i P_iᵀ (∂δ_i/∂T_i) P_i.

No tension: with f ≤ 1/√2 (f = 0.5 here) an admissible stress with equal
normal stresses σ has no tensile principal value (the three cylinders give
σ12² + σ13² + σ23² ≤ 3f²σ²/2 and |σ12σ13σ23| ≤ (fσ/√2)³, so every principal
minor of σ stays positive); not enforced.

FE conventions at this module's boundary: tension positive, Voigt strain
[εxx, εyy, εzz, γyz, γxz, γxy] (engineering shear; the order of
:mod:`skfem_granular.fe.voigt`), stress [σxx, σyy, σzz, σyz, σxz, σxy];
units kgf, cm, kgf/cm².  Rotations by :func:`skfem_granular.fe.voigt.strain_transform`:
ε_axes = Tε ε, σ = Tεᵀ σ_axes, D = Tεᵀ D_axes Tε.  Results do not depend on R.

Every call of the contact law goes through :meth:`ConeLegs.leg` (the one
place to swap in a compiled kernel; :meth:`ConeLegs.slide_leg` is built on
it; :meth:`ConeLegs.gross_slip` sets the law's gross-slip state).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skfem_granular.materials import Material, QUARTZ_1964, check_radius
from skfem_granular.contact import hertz
from skfem_granular.contact.law import COULOMB_TOL
from skfem_granular.contact.law_registry import make_law
from skfem_granular.fe import voigt

#: contact i carries the shears SHEARS_OF[i] (indices into τ = (σ12, σ13, σ23))
#: as its two tangential components; shear k is carried by contacts PAIR[k].
SHEARS_OF = np.array([[0, 1], [0, 2], [1, 2]])
PAIR = np.array([[0, 1], [0, 2], [1, 2]])
#: Voigt index (FE order xx, yy, zz, yz, xz, xy) of the shears σ12, σ13, σ23
VOIGT_OF_SHEAR = np.array([5, 4, 3])
#: a sliding contact's force is ρ f N (inside the law's failure circle)
RHO = 1.0 - 2e-13
#: contacts not at their limit stay inside |T| ≤ ρ_band f N: closer to the
#: failure circle the law's complex-step derivatives lose accuracy; the band
#: between is modelled as on the limit, T = ρ f N n, with λ ≥ λ_min < 0
RHO_BAND = 1.0 - 1e-6
#: wider bands 1 − ρ_band for the points whose solve does not converge with
#: the default (the force of a contact in the band is off by at most this·fN)
WIDE_BANDS = (1e-4, 1e-3)
#: largest step of the shears per point iteration, relative to f·max σ_ii
TRUST = 0.25
#: backward error accepted at a point whose Newton cycles (Fallbacks 4): the
#: compatibility residual relative to the elastic slip fN/H0 (the stress is
#: the law's exact response to a strain that far from the one asked), the
#: Coulomb rows relative to fN
BACKWARD_TOL = 1e-5
#: the model's strain range: the arrays keep their geometry (small strain,
#: Hertz approach 2R|ε| ≪ R), so a strain component beyond this is outside
#: the model; an FE iterate that asks for one (a Newton step on a near
#: singular tangent past a limit load: 10⁸–10¹¹ seen) is refused at once
STRAIN_RANGE = 0.1
_H = 1e-30                      # complex step


class ConeLegs:
    """The only place the cell calls the contact law (the yield-cone law,
    :class:`skfem_granular.contact.yield_cone.YieldConeLaw`, numpy backend):
    straight force legs of m contacts with a 2-component tangential force,
    their derivatives, and the gross-slip state.  Forces kgf, displacements
    cm, compression positive."""

    def __init__(self, law):
        self.law = law
        self.f = law.f
        self.compiled = getattr(law, "backend", "numpy") == "kernel" and law.max_groups is None

    def initial(self, m, N0):
        """m virgin contacts under the normal force N0 (m,)."""
        return self.law.initial_state(m, N0)

    @staticmethod
    def take(state, idx):
        return state.take(idx)

    def _path(self, s, N1, T1):
        N0, T0 = s.N, s.T
        k = self.law.substeps
        for j in range(1, k + 1):
            w = j / k
            s = self.law._force_substep(s, N0 + w * (N1 - N0), T0 + w * (T1 - T0))
        return s

    def leg(self, state, N1, T1):
        """A straight force leg of every contact from ``state`` to (N1 (m,),
        T1 (m, 2)).  Returns (δ (m, 2), ∂δ/∂T (m, 2, 2) with [a, b] = ∂δ_a/∂T_b,
        ∂δ/∂N (m, 2), new state): one vectorised pass of 3m complex contacts
        (complex step in Tx, Ty and N; exact to round-off) with the numpy law
        (``backend="numpy"``), or the compiled plane kernel's legs and
        analytic derivatives (``backend="kernel"``)."""
        if self.compiled:
            new, D = self.law.plane_force_step(state, N1, T1)
            return np.array(new.delta, copy=True), D[:, :, :2].copy(), D[:, :, 2].copy(), new
        m = state.n
        big = type(state)(*(np.concatenate([getattr(state, k)] * 3) for k in state.__slots__))
        Nc = np.concatenate([N1, N1, N1 + 1j * _H]).astype(complex)
        Tc = np.concatenate([T1, T1, T1]).astype(complex)
        Tc[:m, 0] += 1j * _H
        Tc[m:2 * m, 1] += 1j * _H
        s = self._path(big, Nc, Tc)
        d = s.delta
        delta = np.real(d[:m]).copy()
        dT = np.stack([np.imag(d[:m]), np.imag(d[m:2 * m])], axis=2) / _H
        dN = np.imag(d[2 * m:]) / _H
        return delta, dT, dN, s.take(np.arange(m)).real_part()

    def slide_leg(self, state, N1, e, rho, rho_band):
        """Legs of contacts at their limit point ρ f N1 e (e (m, 2) unit):
        (δ (m, 2), dδ/dθ (m, 2), dδ/dN1 (m, 2), λ_min (m,), new state), θ the
        angle of e (de/dθ = t, e turned by +90°), dδ/dN1 the total derivative
        (the limit point moves with N1) and λ_min = −(δ(ρ) − δ(ρ_band))·e ≤ 0
        the slip that takes δ back to the leg's end at ρ_band f N1 e.  The
        derivatives are central differences of :meth:`leg` (one pass of 6m
        contacts): the complex step through the law's closed forms loses its
        accuracy near the failure circle (relative error ~1e-4 at 1e-7 fN from
        it: huge compliance density times vanishing drag) while the function
        itself stays smooth there (its slope along the circle tends to the
        elastic fN/H0)."""
        m = state.n
        t = np.stack([-e[:, 1], e[:, 0]], axis=1)
        hth, hN = 1e-5, 1e-5               # round-off of δ at the limit ~1e-13 relative
        c, sn = np.cos(hth), np.sin(hth)
        ep = c * e + sn * t
        em = c * e - sn * t
        f = self.f
        Ns = np.concatenate([N1, N1, N1, N1 * (1 + hN), N1 * (1 - hN), N1])
        Es = np.concatenate([e, ep, em, e, e, e])
        r = np.concatenate([np.full(5 * m, rho), np.full(m, rho_band)])
        big = type(state)(*(np.concatenate([getattr(state, k)] * 6) for k in state.__slots__))
        d, _, _, s = self.leg(big, Ns, (r * f * Ns)[:, None] * Es)
        d = d.reshape(6, m, 2)
        dth = (d[1] - d[2]) / (2 * hth)
        dN = (d[3] - d[4]) / (2 * hN * np.where(N1 > 0, N1, 1.0))[:, None]
        lam_min = -np.sum((d[0] - d[5]) * e, axis=1)
        return d[0].copy(), dth, dN, np.minimum(lam_min, 0.0), s.take(np.arange(m))

    def gross_slip(self, state, mask, N, e, delta):
        """Contacts ``mask`` of ``state`` in gross slip: T = fN e (e (m, 2)
        unit), every circle tangent at T, carrying δ (m, 2).  In place."""
        self.law._set_gross_slip(state, mask, N, self.f * N, e, delta)
        state.delta[mask] = delta[mask]
        return state

    @staticmethod
    def put(state, idx, sub):
        """``state`` with the contacts ``idx`` replaced by ``sub`` (group
        storage grown to the larger capacity).  In place; returns it."""
        G = max(state.capacity, sub.capacity)
        state.pad(G)
        sub.pad(G)
        for k in state.__slots__:
            getattr(state, k)[idx] = getattr(sub, k)
        return state

    @staticmethod
    def set_delta(state, mask, delta):
        state.delta[mask] = delta[mask]
        return state

    @staticmethod
    def groups(state):
        return np.asarray(state.ng)


@dataclass
class ElementState3D:
    """The state of every quadrature point (n = n_el·n_qp), kept twice.

    contacts: the law states of the 3n contacts (contact-major: contact i of
    point p at i·n + p); strain (6, n_el, n_qp): FE strain; N (n, 3): normal
    forces (kgf); tau (n, 3): σ12, σ13, σ23 in the array's axes (kgf/cm²);
    slip, open (n, 3): gross slip (λ_i > 0) and open flags per contact;
    limit (n, 3): contacts at their limit T = ρ f N n (the active set S,
    gross slip or the band); tie (n, 3): the contact of S a contact at its
    limit is tied to (in series along one shear), −1 if none; lam (n, 3): the slip multipliers λ_i (cm) of
    the last step; err (n,): the backward error (relative to the contacts'
    f N) of the iterate a point was taken at in the last step, at any of its
    sub-increments (Fallbacks 4 and 5; 0 for a converged solve)."""

    contacts: object
    strain: np.ndarray
    N: np.ndarray
    tau: np.ndarray
    slip: np.ndarray
    limit: np.ndarray
    tie: np.ndarray
    open: np.ndarray
    lam: np.ndarray
    err: np.ndarray | None = None                   # None: zeros (a state without fallbacks)

    def __post_init__(self):
        if self.err is None:
            self.err = np.zeros(self.N.shape[0])


#: the per-point fields of :class:`ElementState3D` ((n, 3); err (n,))
_POINT_FIELDS = ("N", "tau", "slip", "limit", "tie", "open", "lam", "err")


def check_rotations(rotations, tol=1e-10):
    """(n_el, 3, 3) float array of proper rotations (rows: the array's axes
    in global components); ValueError naming ``rotations`` otherwise."""
    Q = np.asarray(rotations, dtype=float)
    if Q.ndim == 2:
        Q = Q[None]
    if Q.ndim != 3 or Q.shape[1:] != (3, 3) or Q.shape[0] < 1:
        raise ValueError(f"rotations must have shape (n_el, 3, 3), got {np.shape(rotations)}")
    if not np.all(np.isfinite(Q)):
        raise ValueError("rotations must be finite")
    err = np.abs(np.einsum("eij,ekj->eik", Q, Q) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(Q)
    bad = (err > tol) | (det < 0)
    if np.any(bad):
        e = int(np.flatnonzero(bad)[0])
        raise ValueError(f"rotations[{e}] must be a proper rotation (Q Qᵀ = I to {tol:g}, det Q = +1), "
                         f"got |Q Qᵀ − I| = {err[e]:.3g}, det = {det[e]:.6g}")
    return Q


def _open_free(N):
    """Open contacts (N ≤ 0) (m, 3) and the shears not fixed by one (m, 3)."""
    opn = N <= 0
    return opn, ~(opn[:, PAIR[:, 0]] | opn[:, PAIR[:, 1]])


def _solve6(J, R):
    """x with J x = R for (m, 6, 6) and R (m, 6) or (m, 6, k); least squares
    (pseudo-inverse) where J is singular."""
    vec = R.ndim == 2
    Rm = R[..., None] if vec else R
    try:
        x = np.linalg.solve(J, Rm)
    except np.linalg.LinAlgError:
        x = np.linalg.pinv(J) @ Rm
    return x[..., 0] if vec else x


def _slip_columns(p, pn):
    """(m, 3, 3): column i = P_iᵀ n_i, the slip direction of contact i in τ
    space (n_i = P_iτ/|P_iτ|; zero where P_iτ = 0)."""
    m = p.shape[0]
    nv = p / np.where(pn > 0, pn, 1.0)[..., None]
    C = np.zeros((m, 3, 3))
    for i in range(3):
        for a in range(2):
            C[:, SHEARS_OF[i, a], i] = nv[:, i, a]
    return C


def _independent(C, S, tol=1e-10):
    """(m,) True where the slip columns of the contacts in S (m, 3) are
    linearly independent (det of their Gram matrix > tol; columns are unit)."""
    G = np.einsum("mki,mkj->mij", C, C)
    both = S[:, :, None] & S[:, None, :]
    G = np.where(both, G, np.eye(3))
    return np.linalg.det(G) > tol


def _joiners(cand, act, p, pn, N):
    """Contacts that join the active set, weakest (smallest N) first, each
    only if its slip direction is independent of those already sliding.  A
    candidate that is not is *blocked*: in series with a sliding contact along
    one shear (e.g. contacts 1 and 2 at equal N in simple shear γ12), its
    cylinder is implied by the sliding one's and the split of the slip
    between them is immaterial (the 2-D element lets the weak contact slide).
    Returns (join, blocked), (m, 3) bool.  Only the points with a candidate
    are looked at (the others' rows are independent and stay False)."""
    join = np.zeros_like(cand)
    rows = np.flatnonzero(cand.any(axis=1))
    if rows.size == 0:
        return join, cand.copy()
    cand_r = cand[rows]
    C = _slip_columns(p[rows], pn[rows])
    order = np.argsort(np.where(cand_r, N[rows], np.inf), axis=1, kind="stable")
    S = act[rows].copy()
    jr = np.zeros_like(cand_r)
    r = np.arange(rows.size)
    for k in range(3):
        j = order[:, k]
        c = cand_r[r, j]
        w = np.flatnonzero(c)
        if w.size == 0:
            continue
        trial = S[w].copy()
        trial[np.arange(w.size), j[w]] = True
        ok = w[_independent(C[w], trial)]
        S[ok, j[ok]] = True
        jr[ok, j[ok]] = True
    join[rows] = jr
    return join, cand & ~join


def _partners(blocked, S, p, pn):
    """(m, 3) int: for each blocked contact the contact of S it is in series
    with along one shear (slip columns parallel), −1 if none.  Only the
    points with a blocked contact are looked at."""
    out = np.full(blocked.shape, -1)
    rows = np.flatnonzero(blocked.any(axis=1))
    if rows.size == 0:
        return out
    C = _slip_columns(p[rows], pn[rows])
    b, Sr, o = blocked[rows], S[rows], out[rows]
    for j in range(3):
        for i in range(3):
            if i == j:
                continue
            par = np.abs(np.sum(C[:, :, i] * C[:, :, j], axis=1)) >= 1 - 1e-9
            w = b[:, j] & Sr[:, i] & par & (o[:, j] < 0)
            o[w, j] = i
    out[rows] = o
    return out


def _weakest_in_series(act, tie, N):
    """Of two contacts in series along one shear (a contact tied to one of
    S), the one with the smaller normal force carries the constraint: its
    cylinder |T| ≤ fN is the smaller, the other's is then implied.  Where a
    tied contact is weaker than its partner the two swap (the partner's other
    tied contacts follow).  Returns (act, tie, swapped (m,) bool)."""
    act, tie = act.copy(), tie.copy()
    swapped = np.zeros(act.shape[0], dtype=bool)
    r = np.arange(act.shape[0])
    for j in range(3):
        i = tie[:, j]
        w = (i >= 0) & (N[:, j] < N[r, np.maximum(i, 0)])
        if not np.any(w):
            continue
        rw, iw = r[w], i[w]
        act[rw, iw] = False
        act[rw, j] = True
        for k in range(3):
            follow = tie[rw, k] == iw
            tie[rw[follow], k] = j
        tie[rw, iw] = j
        tie[rw, j] = -1
        swapped |= w
    return act, tie, swapped


def _empty_report():
    return dict(steps=0, steps_with_fallbacks=0, points_widened_max=0, widest_band=1.0 - RHO_BAND,
                points_subdivided_max=0, subincrements_max=1, points_backward=0, points_backward_max=0,
                points_at_band=0, backward_tol=BACKWARD_TOL)


class ArrayElementMaterial3D:
    """sc-array material (3-D) at every quadrature point of a mesh.

    Parameters
    ----------
    rotations : (n_el, 3, 3) proper rotation of each element's array (rows:
        the array's axes 1, 2, 3 in global components).
    n_qp : quadrature points per element.
    material : sphere material (default QUARTZ_1964).
    radius : sphere radius R (cm; results do not depend on it).
    law_options : options of the yield-cone law (checked by the law), e.g.
        ``substeps`` of every load step (default 1 here), ``backend``:
        "kernel" (default: the compiled plane kernel, analytic derivatives,
        bounded history) or "numpy" (the reference: unbounded history,
        complex-step derivatives; 7–10× slower per point).
    tol : relative tolerance of the point solve (default 1e-12);
        max_iterations : its iteration cap (default 30; the fallbacks of the
        module docstring beyond it: a point still cycling after 30
        iterations rarely converges by 60, and each fallback costs a solve);
        max_subdivisions : the smallest sub-increment of a step is
        2^−max_subdivisions of it (integer in [0, 20], default 10; 0: no
        sub-increments, RuntimeError where the plain and widened-band solves
        fail).

    Implements the cell protocol :class:`skfem_granular.fe.cells.protocol.Cell`
    (``n_voigt = 6``; ``initial_strain`` is NaN until :meth:`set_isotropic`).
    """

    n_voigt = 6
    initial_strain = float("nan")

    def __init__(self, rotations, n_qp, material: Material = QUARTZ_1964, radius=1.0, law_options=None,
                 tol=1e-12, max_iterations=30, max_subdivisions=10):
        Q = check_rotations(rotations)
        if isinstance(n_qp, bool) or not isinstance(n_qp, (int, np.integer)) or n_qp < 1:
            raise ValueError(f"n_qp must be an integer >= 1, got {n_qp!r}")
        if not (isinstance(tol, (int, float)) and 0 < tol < 1e-3):
            raise ValueError(f"tol must be a number in (0, 1e-3), got {tol!r}")
        if isinstance(max_iterations, bool) or not isinstance(max_iterations, (int, np.integer)) \
                or not 1 <= max_iterations <= 10000:
            raise ValueError(f"max_iterations must be an integer in [1, 10000], got {max_iterations!r}")
        if isinstance(max_subdivisions, bool) or not isinstance(max_subdivisions, (int, np.integer)) \
                or not 0 <= max_subdivisions <= 20:
            raise ValueError(f"max_subdivisions must be an integer in [0, 20], got {max_subdivisions!r}")
        self.n_el = Q.shape[0]
        self.n_qp = int(n_qp)
        self.n = self.n_el * self.n_qp
        self.material = material
        self.R = check_radius(radius)
        self.area = 4.0 * self.R * self.R
        self.tol = float(tol)
        self.max_iterations = int(max_iterations)
        self.max_subdivisions = int(max_subdivisions)
        opts = {"substeps": 1, "backend": "kernel", **(law_options or {})}
        self.legs = ConeLegs(make_law("yield-cone", material=material, radius=self.R, **opts))
        self.f = self.legs.f
        self.rotations = Q
        Te = voigt.strain_transform(Q)                                    # (n_el, 6, 6)
        self.Tr = np.repeat(Te[:, None], self.n_qp, axis=1).reshape(self.n, 6, 6)
        self.committed: ElementState3D | None = None
        self.trial: ElementState3D | None = None
        self.last_iterations = 0
        self.iterations_total = 0
        self.last_subdivided = 0            # points of the last integrate solved in sub-increments
        self.last_subincrements = 1         # the largest number of sub-increments a point took
        self.last_widened = 0               # points of the last integrate solved with a widened band
        self.last_failed_plain = 0          # points of the last integrate whose plain solve failed
        self.subincrements_total = 0        # point sub-increments solved so far
        self.backward_total = 0             # points taken at their backward error so far (Fallbacks 4)
        self.last_backward = 0              # points of the last integrate taken at their backward error
        self.last_resort = 0                # points of the last integrate given Fallbacks 5
        self.last_band = 1.0 - RHO_BAND     # the widest band of the last integrate
        self._report = _empty_report()      # the fallbacks of the committed states (point_solve_report)
        self.step_band = None               # (n,) the widest band 1 − ρ_band each point has needed in this step
        self.step_subdivided = None         # (n,) the points solved in sub-increments in this step

    # ------------------------------------------------------------- state
    def set_isotropic(self, sigma0):
        """Committed state exactly under isotropic compression σ0 > 0
        (kgf/cm²), no tangential history.  Returns the FE strain
        (6, n_el, n_qp) (εxx = εyy = εzz = −α(4R²σ0)/(2R), no shear)."""
        sigma0 = float(sigma0)
        if not (sigma0 > 0 and np.isfinite(sigma0)):
            raise ValueError(f"sigma0 must be > 0 (kgf/cm², compression), got {sigma0!r}")
        N0 = sigma0 * self.area
        e0 = float(hertz.approach(N0, self.material, self.R)) / (2 * self.R)
        strain = np.zeros((6, self.n_el, self.n_qp))
        strain[:3] = -e0
        self.initial_strain = -e0
        z = np.zeros((self.n, 3))
        self.committed = ElementState3D(contacts=self.legs.initial(3 * self.n, np.full(3 * self.n, N0)),
                                        strain=strain, N=np.full((self.n, 3), N0), tau=z.copy(),
                                        slip=np.zeros((self.n, 3), bool), limit=np.zeros((self.n, 3), bool),
                                        tie=np.full((self.n, 3), -1), open=np.zeros((self.n, 3), bool),
                                        lam=z.copy())
        self.trial = None
        self._forget_fallbacks()
        self._report = _empty_report()
        return strain.copy()

    def commit(self):
        if self.trial is None:
            raise RuntimeError("commit() without a trial state: call integrate() first")
        self.committed, self.trial = self.trial, None
        r = self._report
        r["steps"] += 1
        if self.last_failed_plain or self.last_backward:
            r["steps_with_fallbacks"] += 1
        r["points_widened_max"] = max(r["points_widened_max"], self.last_widened)
        r["widest_band"] = max(r["widest_band"], self.last_band)
        r["points_subdivided_max"] = max(r["points_subdivided_max"], self.last_subdivided)
        r["subincrements_max"] = max(r["subincrements_max"], self.last_subincrements)
        r["points_backward"] += self.last_backward
        r["points_backward_max"] = max(r["points_backward_max"], self.last_backward)
        r["points_at_band"] += self.last_resort
        if self.last_resort:
            r["backward_tol"] = max(r["backward_tol"], self.last_band)
        self._forget_fallbacks()

    def point_solve_report(self):
        """What the point solve's fallbacks (module docstring) did in the
        committed states since :meth:`set_isotropic` — the error indicators
        of a run: ``steps`` committed; ``steps_with_fallbacks``, those in
        which some point needed one; ``points_widened_max``, the most points
        of one committed state on a widened band, and ``widest_band`` (force
        error bound of a contact in the band, relative to fN: 10⁻⁶ is the
        default band, 10⁻⁴ and 10⁻³ the wide ones); ``points_subdivided_max``
        and ``subincrements_max``, points solved in sub-increments and the
        most sub-increments of one point; ``points_backward`` (summed over
        the committed states) and ``points_backward_max``, points taken at
        their backward error, bounded by ``backward_tol`` (of the elastic
        slip fN/H0: BACKWARD_TOL, or the widest band of a committed state
        with ``points_at_band``, the points given Fallbacks 5)."""
        return dict(self._report, points=self.n)

    def stress_error(self):
        """A bound on the error of the stress of the last :meth:`integrate`
        (6, n_el, n_qp), kgf/cm², every component: the optional member of the
        cell protocol by which the Newton solver knows how far its residual
        can fall (:mod:`skfem_granular.fe.newton`).  Where a point's stress
        is not a smooth function of its strain, a Newton iterate cannot
        resolve it: at a point taken at an iterate of backward error e
        (Fallbacks 4, 5: a force error ≤ e f N per contact, the stored
        ``err``), and at a contact on the edge of its band b (in S without
        gross slip, or outside S within 2b f N of its cap: joining or
        leaving S moves its force by up to b f N).  Per point the force
        error bound e_i f N_i of its contacts, e_i = err + b on the band's
        edge, bounds each shear by max_i e_i f N_i / A and the stress tensor
        (Frobenius, three shears) by √6 of that.  Zero at a point solved
        exactly inside its bands."""
        st = self.trial
        if st is None:
            raise RuntimeError("no trial state (integrate first)")
        band = self.step_band                       # set by every integrate
        fN = self.f * np.where(st.open, 0.0, st.N)
        tv = self.area * st.tau[:, SHEARS_OF]
        Tn = np.sqrt(np.sum(tv * tv, axis=2))
        edge = ~st.open & ((st.limit & ~st.slip) | (~st.limit & (Tn >= (1.0 - 2.0 * band[:, None]) * fN)))
        e = st.err[:, None] + np.where(edge, band[:, None], 0.0)
        s = np.sqrt(6.0) * np.max(e * fN, axis=1) / self.area
        return np.broadcast_to(s.reshape(self.n_el, self.n_qp), (6, self.n_el, self.n_qp))

    def revert(self):
        self.trial = None
        self._forget_fallbacks()

    def _forget_fallbacks(self):
        """A new step (after commit, revert or set_isotropic): every point
        starts again with the plain solve (module docstring, Fallbacks 3)."""
        self.step_band = None
        self.step_subdivided = None

    # ------------------------------------------------------- point problem
    def _contacts_of(self, idx, n):
        """Indices of the 3 contacts of the points idx in the contact-major
        state of n points."""
        return np.concatenate([idx, idx + n, idx + 2 * n])

    def _system(self, cs, N, tau, act, lam, gam, free, opn, tie, rb):
        """Residual (m, 6) and Jacobian (m, 6, 6) of the point problem in
        x = (τ, λ) at m points, with dR/dN (m, 6, 3) and the contact legs.
        Frozen unknowns (shears of open contacts, λ of contacts not in S)
        get identity rows (their residual is the unknown itself).  A contact
        tied to one in S (``tie`` ≥ 0: in series with it along one shear) is
        on its limit too, with λ equal to its partner's."""
        m = N.shape[0]
        lim = act | (tie >= 0)
        A, f = self.area, self.f
        Tv = A * tau[:, SHEARS_OF]                                         # (m, 3, 2)
        Tn = np.sqrt(np.sum(Tv * Tv, axis=2))
        pos = Tn > 0
        nv = np.where(pos[..., None], Tv / np.where(pos, Tn, 1.0)[..., None], np.array([1.0, 0.0]))
        Nl = np.where(opn, 0.0, N)
        Tlim = RHO * f * Nl
        Te = np.where(lim[..., None], Tlim[..., None] * nv, Tv)
        Te = np.where(opn[..., None], 0.0, Te)
        delta, C, dN, states = self.legs.leg(cs, Nl.T.ravel(), Te.transpose(1, 0, 2).reshape(3 * m, 2))
        delta = delta.reshape(3, m, 2).transpose(1, 0, 2)
        C = C.reshape(3, m, 2, 2).transpose(1, 0, 2, 3)
        dN = dN.reshape(3, m, 2).transpose(1, 0, 2)
        tv = np.stack([-nv[..., 1], nv[..., 0]], axis=-1)                 # n turned by +90°
        dth = np.zeros((m, 3, 2))
        lam_min = np.zeros((m, 3))
        sl = lim.T.ravel()                                                 # contact-major
        if np.any(sl):
            w = np.flatnonzero(sl)
            nvf = nv.transpose(1, 0, 2).reshape(3 * m, 2)
            d_s, dth_s, dN_s, lmin_s, st_s = self.legs.slide_leg(self.legs.take(cs, w), Nl.T.ravel()[w],
                                                                 nvf[w], RHO, np.tile(rb, 3)[w])
            states = self.legs.put(states, w, st_s)
            ci, pi = np.divmod(w, m)
            lam_min[pi, ci] = lmin_s
            delta[pi, ci] = d_s
            dth[pi, ci] = dth_s
            dN[pi, ci] = dN_s
        lam_a = np.where(lim, lam, 0.0)
        d_eff = delta + lam_a[..., None] * nv
        R = np.zeros((m, 6))
        J = np.zeros((m, 6, 6))
        dRdN = np.zeros((m, 6, 3))
        Tns = np.where(pos, Tn, 1.0)
        # sliding: δ_eff = δ(ρ f N n) + λ n depends on τ through θ (dθ = A tᵀ dP_iτ / |T_i|)
        M_slide = ((dth + lam_a[..., None] * tv)[..., :, None] * tv[..., None, :]) * (A / Tns)[..., None, None]
        M = np.where(lim[..., None, None], M_slide, A * C)                # dδ_eff,i/d(P_i τ)
        dNe = dN                                                           # sliding: total, at fixed n
        for i in range(3):
            for a in range(2):
                ka = SHEARS_OF[i, a]
                R[:, ka] += d_eff[:, i, a]
                dRdN[:, ka, i] += dNe[:, i, a]
                J[:, ka, 3 + i] += np.where(lim[:, i], nv[:, i, a], 0.0)
                J[:, 3 + i, ka] += np.where(act[:, i], A * nv[:, i, a], 0.0)
                for b in range(2):
                    J[:, ka, SHEARS_OF[i, b]] += M[:, i, a, b]
        R[:, :3] -= 2 * self.R * gam
        R[:, 3:] = np.where(act, Tn - Tlim, lam)
        dRdN[:, 3:, :] = np.where(act[:, :, None], -RHO * f * np.eye(3), 0.0)
        tied = tie >= 0
        if np.any(tied):
            r = np.arange(m)
            for j in range(3):
                w = tied[:, j]
                i = tie[w, j]
                R[w, 3 + j] = lam[w, j] - lam[r[w], i]
                J[w, 3 + j, :] = 0.0
                J[w, 3 + j, 3 + j] = 1.0
                J[r[w], 3 + j, 3 + i] = -1.0
        frozen = np.concatenate([~free, ~lim], axis=1)                   # (m, 6)
        R = np.where(frozen, np.concatenate([tau, lam], axis=1), R)
        J = np.where(frozen[:, :, None], np.eye(6), J)
        dRdN = np.where(frozen[:, :, None], 0.0, dRdN)
        return R, J, dRdN, delta, states, nv, lam_min

    def _solve(self, comm, N, gam, rb):
        """Newton with active set on (τ, λ) at every point of ``comm`` (module
        docstring).  Returns (τ, λ, S, tie, open, free, converged (n,) bool,
        iterations); keeps in ``_last_best`` (backward error (n,), τ, λ, S,
        tie) each point's iterate of smallest backward error (Fallbacks 4)."""
        n, A, f = N.shape[0], self.area, self.f
        r3 = np.arange(n)
        opn, free = _open_free(N)
        cap = rb[:, None] * f * np.where(opn, 0.0, N) / A                    # inside: |P_i τ| ≤ cap_i
        tau = np.where(free, comm.tau, 0.0)
        # a contact whose two shears are both fixed by open contacts carries no
        # shear and cannot slide: it starts outside S
        can = ~opn & free[:, SHEARS_OF].any(axis=2)
        act = comm.limit & can & (comm.tie < 0)
        tie = np.where(can & (comm.tie >= 0), comm.tie, -1)
        tie = np.where((tie >= 0) & act[r3[:, None], np.maximum(tie, 0)], tie, -1)
        act, tie, _ = _weakest_in_series(act, tie, N)
        a = tau[:, SHEARS_OF]
        an = np.sqrt(np.sum(a * a, axis=2))
        lim = np.where(act | (tie >= 0), RHO * f * np.where(opn, 0.0, N) / A, cap)
        over = np.where(~opn & (an > lim), lim / np.where(an > 0, an, 1.0), 1.0)
        tau = tau * over.min(axis=1)[:, None]
        lam = np.zeros((n, 3))
        tau_scale = f * np.max(np.where(opn, 0.0, N), axis=1) / A + 1e-300
        H0 = hertz.tangential_stiffness(np.where(opn, 1.0, N), self.material, self.R)
        lam_scale = np.max(np.where(opn, 0.0, f * N / H0), axis=1) + 1e-300
        conv = np.zeros(n, dtype=bool)
        prev = np.full(n, np.inf)
        tabu = np.zeros((n, 3), dtype=bool)
        plain = np.zeros(n, dtype=bool)
        fac = np.ones(n)
        base_rn = np.full(n, np.inf)
        base_t, base_dt, base_l, base_dl = (np.zeros((n, 3)) for _ in range(4))
        dead = np.zeros(n, dtype=bool)
        best_e = np.full(n, np.inf)
        best = [tau.copy(), lam.copy(), act.copy(), tie.copy()]
        it = 0
        for it in range(1, self.max_iterations + 1):
            idx = np.flatnonzero(~conv & ~dead)
            # a point whose iterate put a contact outside S beyond its Coulomb
            # limit (Eq. 9) has no force leg (the law refuses the target): its
            # solve fails here, and is retried with a wider band, then in
            # sub-increments (integrate)
            tv = tau[idx][:, SHEARS_OF]
            off = ~(act[idx] | (tie[idx] >= 0)) & ~opn[idx]
            beyond = off & (A * np.sqrt(np.sum(tv * tv, axis=2)) > f * N[idx] * (1.0 + COULOMB_TOL) + 1e-300)
            if np.any(beyond):
                gone = beyond.any(axis=1)
                dead[idx[gone]] = True
                idx = idx[~gone]
            if idx.size == 0:
                it -= 1
                break
            m = idx.size
            r = np.arange(m)
            self.iterations_total += m
            cs = self.legs.take(comm.contacts, self._contacts_of(idx, n))
            ti, li, ai, oi, fi, ci = tau[idx], lam[idx], act[idx], opn[idx], free[idx], cap[idx]
            tj = tie[idx]
            R, J, _, _, _, _, lmin = self._system(cs, N[idx], ti, ai, li, gam[idx], fi, oi, tj, rb[idx])
            # backtracking: a plain step that did not reduce the compatibility
            # residual is halved (up to 6 times) from its base; the law's δ(T)
            # has kinks (a circle just touched), where Newton alone can cycle
            rn = np.abs(R[:, :3]).max(axis=1) / lam_scale[idx]
            # the iterate of smallest backward error so far (Fallbacks 4)
            rc = np.where(ai, np.abs(R[:, 3:]) / np.maximum(f * N[idx], 1e-300),
                          np.where(tj >= 0, np.abs(R[:, 3:]) / lam_scale[idx, None], 0.0))
            e_b = np.maximum(rn, rc.max(axis=1))
            nb = e_b < best_e[idx]
            if np.any(nb):
                w = idx[nb]
                best_e[w] = e_b[nb]
                for arr, cur in zip(best, (ti, li, ai, tj)):
                    arr[w] = cur[nb]
            bt = plain[idx] & (rn >= base_rn[idx]) & (fac[idx] > 1.0 / 64)
            if np.any(bt):
                b = idx[bt]
                fac[b] *= 0.5
                tau[b] = base_t[b] + fac[b, None] * base_dt[b]
                lam[b] = base_l[b] + fac[b, None] * base_dl[b]
                k = ~bt
                idx, ti, li, ai, oi, fi, ci, tj = idx[k], ti[k], li[k], ai[k], oi[k], fi[k], ci[k], tj[k]
                R, J, lmin, rn = R[k], J[k], lmin[k], rn[k]
                m = idx.size
                r = np.arange(m)
                if m == 0:
                    continue
            dx = -_solve6(J, R)
            # trust region: a step of τ at most TRUST · f·max σ_ii
            big = np.abs(dx[:, :3]).max(axis=1) / (TRUST * tau_scale[idx])
            dx = dx / np.maximum(big, 1.0)[:, None]
            dt, dl = dx[:, :3], dx[:, 3:]
            p = ti[:, SHEARS_OF]
            q = dt[:, SHEARS_OF]
            pn = np.sqrt(np.sum(p * p, axis=2))
            tied = tj >= 0
            # active-set changes (below the tolerance they are none: no cycling
            # at a corner): a contact at its inside cap whose step points out
            # joins S (weakest first, if independent; a dependent one in series
            # with a contact of S along one shear is tied to it); a contact of S
            # whose λ (with its tied partners') falls below λ_min leaves S
            on = ~ai & ~tied & ~oi & (pn >= ci * (1 - 1e-10))
            push = np.sum(p * q, axis=2) / np.where(pn > 0, pn, 1.0)
            cand = on & (push > self.tol * tau_scale[idx, None]) & ~tabu[idx]
            join, blocked = _joiners(cand, ai, p, pn, N[idx])
            new_tie = _partners(blocked, ai | join, p, pn)
            lsum = li + dl
            lms = lmin.copy()
            for j in range(3):
                w = tied[:, j]
                np.add.at(lsum, (r[w], tj[w, j]), li[w, j] + dl[w, j])
                np.add.at(lms, (r[w], tj[w, j]), lmin[w, j])
            leave = ai & (lsum < lms - self.tol * lam_scale[idx, None])
            # ties end with their partner or when the two stop being collinear
            Cs = _slip_columns(p, pn)
            part = np.maximum(tj, 0)
            untie = np.zeros_like(tied)
            for j in range(3):
                w = tied[:, j]
                cj = Cs[r, :, j]
                ci_ = Cs[r, :, part[:, j]]
                dot = np.abs(np.sum(cj * ci_, axis=1))
                untie[:, j] = w & (leave[r, part[:, j]] | (dot < 1 - 1e-9))
            change = np.any(join | leave | untie | (new_tie >= 0), axis=1)
            # admissibility guard: the contacts not in S stay inside their cap
            # (a blocked or tied contact's cylinder is implied by S)
            pp = np.sum(p * p, axis=2)
            pq = np.sum(p * q, axis=2)
            qq = np.sum(q * q, axis=2)
            outside = np.sum((p + q) ** 2, axis=2) > (ci * (1 + 1e-12)) ** 2
            disc = np.sqrt(np.maximum(pq * pq - qq * (pp - ci * ci), 0.0))
            # a contact on its cap stepping along it (not out) is projected back
            # radially after the step instead (projected Newton)
            along = on & ~join & ~blocked
            guard = outside & ~ai & ~tied & ~oi & ~blocked & ~along & (qq > 0)
            s_i = np.where(guard, (-pq + disc) / np.where(qq > 0, qq, 1.0), 1.0)
            s = np.clip(s_i.min(axis=1), 0.0, 1.0)
            s = np.where(change, 0.0, s)
            tn = ti + s[:, None] * dt
            back = leave | untie | along
            for i in range(3):
                # a contact leaving S (or untied) goes back to its inside cap
                pv = tn[:, SHEARS_OF[i]]
                rr = np.sqrt(np.sum(pv * pv, axis=1))
                sc = np.where(back[:, i] & (rr > ci[:, i]), ci[:, i] / np.where(rr > 0, rr, 1.0), 1.0)
                tn[:, SHEARS_OF[i]] = pv * sc[:, None]
            base_t[idx], base_dt[idx], base_rn[idx] = ti, tn - ti, rn
            fac[idx] = 1.0
            tau[idx] = tn
            ln = np.where(change[:, None], li, li + dl)
            an_ = (ai | join) & ~leave
            tn_ = np.where(untie, -1, tj)
            tn_ = np.where(new_tie >= 0, new_tie, tn_)
            ln = np.where(join | (new_tie >= 0), 0.0, ln)
            lam[idx] = np.where(an_ | (tn_ >= 0), ln, 0.0)
            an_, tn_, swap = _weakest_in_series(an_, tn_, N[idx])
            change |= swap
            act[idx] = an_
            tie[idx] = tn_
            tabu[idx] = leave                  # no rejoining in the next iteration
            base_l[idx], base_dl[idx] = li, lam[idx] - li
            plain[idx] = ~change & (s == 1.0)
            err = np.maximum(np.abs(dt).max(axis=1) / tau_scale[idx],
                             np.abs(np.where(ai | tied, dl, 0.0)).max(axis=1) / lam_scale[idx])
            # converged: a step below tol, or a step at the round-off floor
            # (below 1e4·tol and no longer halving)
            floor = (err <= 1e4 * self.tol) & (err >= 0.5 * prev[idx])
            prev[idx] = np.where(change, np.inf, err)
            conv[idx] = ~change & (s == 1.0) & ((err <= self.tol) | floor)
        self._last_best = (best_e, *best)
        return tau, lam, act, tie, opn, free, conv, it

    # ----------------------------------------------------------- integrate
    def _take(self, st, idx):
        """The state of the points idx (n points in ``st``); strain dropped."""
        n = st.N.shape[0]
        return ElementState3D(contacts=self.legs.take(st.contacts, self._contacts_of(idx, n)), strain=None,
                              **{k: getattr(st, k)[idx].copy() for k in _POINT_FIELDS})

    def _put(self, st, idx, sub):
        """``st`` with the points idx replaced by those of ``sub``.  In place."""
        n = st.N.shape[0]
        st.contacts = self.legs.put(st.contacts, self._contacts_of(idx, n), sub.contacts)
        for k in _POINT_FIELDS:
            getattr(st, k)[idx] = getattr(sub, k)
        return st

    def _step(self, comm, ea, rb, given=None):
        """One load step of m points from their state ``comm`` to the axes
        strain ea (m, 6) (FE signs, Voigt order of the module docstring).
        Returns (converged (m,) bool, stress (m, 6), tangent (m, 6, 6) in the
        array's axes, trial state of the converged points (the others keep
        their committed state), iterations); kgf/cm².  ``given`` = (τ, λ,
        S, tie) (m, 3) each: no solve, the step is finished at that iterate
        (Fallbacks 4)."""
        m, R = ea.shape[0], self.R
        alpha = 2 * R * (-ea[:, :3])                                        # approaches (m, 3)
        N = hertz.force(alpha, self.material, R)
        k = hertz.stiffness(alpha, self.material, R)
        gam = ea[:, VOIGT_OF_SHEAR]                                        # γ12, γ13, γ23
        if given is None:
            tau, lam, act, tie, opn, free, ok, it = self._solve(comm, N, gam, rb)
        else:
            tau, lam, act, tie = given
            opn, free = _open_free(N)
            ok, it = np.ones(m, dtype=bool), 0
        sax = np.zeros((m, 6))
        Dax = np.zeros((m, 6, 6))
        if np.all(ok):
            g, cs = slice(None), comm.contacts
        else:
            g = np.flatnonzero(ok)
            cs = self.legs.take(comm.contacts, self._contacts_of(g, m))
        out = self._finish(cs, N[g], k[g], gam[g], tau[g], lam[g], act[g], tie[g], opn[g], free[g], rb[g])
        sax[g], Dax[g] = out[0], out[1]
        if np.all(ok):
            return ok, sax, Dax, out[2], it
        trial = self._take(comm, np.arange(m))
        return ok, sax, Dax, self._put(trial, g, out[2]), it

    def _finish(self, cs, N, k, gam, tau, lam, act, tie, opn, free, rb):
        """Stress (m, 6), consistent tangent (m, 6, 6) (array's axes, FE
        signs) and trial state at m converged points (module docstring)."""
        n, R, A = N.shape[0], self.R, self.area
        Rs, J, dRdN, delta, states, nv, _ = self._system(cs, N, tau, act, lam, gam, free, opn, tie, rb)
        rhs = np.zeros((n, 6, 6))
        rhs[:, :3, :3] = np.where(free[:, :, None], 2 * R * np.eye(3), 0.0)     # −∂R/∂γ
        rhs[:, :, 3:] = -dRdN
        sol = _solve6(J, rhs)                                                   # dx/d(γ, N)
        dtau_dgam = sol[:, :3, :3]
        dtau_dN = sol[:, :3, 3:]
        # contact states: gross slip on S, kinematics of the open contacts
        lim = act | (tie >= 0)
        slip = lim & (lam > 0)
        Nl = np.where(opn, 0.0, N)
        d_all = delta + np.where(lim, lam, 0.0)[..., None] * nv
        if np.any(slip):
            states = self.legs.gross_slip(states, slip.T.ravel(), Nl.T.ravel(),
                                          nv.transpose(1, 0, 2).reshape(3 * n, 2),
                                          d_all.transpose(1, 0, 2).reshape(3 * n, 2))
        band = lim & ~slip
        if np.any(band):
            states = self.legs.set_delta(states, band.T.ravel(), d_all.transpose(1, 0, 2).reshape(3 * n, 2))
        if np.any(opn):
            for i in range(3):
                for a in range(2):
                    kk = SHEARS_OF[i, a]
                    j = PAIR[kk, 1] if PAIR[kk, 0] == i else PAIR[kk, 0]
                    b = int(np.flatnonzero(SHEARS_OF[j] == kk)[0])
                    d_all[:, i, a] = np.where(opn[:, i], 2 * R * gam[:, kk] - d_all[:, j, b], d_all[:, i, a])
            states = self.legs.set_delta(states, opn.T.ravel(), d_all.transpose(1, 0, 2).reshape(3 * n, 2))
        sax = np.zeros((n, 6))
        sax[:, :3] = -Nl / A
        sax[:, VOIGT_OF_SHEAR] = tau
        Dax = np.zeros((n, 6, 6))
        Dax[:, [0, 1, 2], [0, 1, 2]] = k * 2 * R / A
        V = VOIGT_OF_SHEAR
        Dax[:, V[:, None], V[None, :]] = dtau_dgam
        Dax[:, V[:, None], np.arange(3)[None, :]] = dtau_dN * (-k * 2 * R)[:, None, :]
        trial = ElementState3D(contacts=states, strain=None, N=Nl, tau=tau, slip=slip, limit=lim, tie=tie,
                               open=opn, lam=np.where(lim, lam, 0.0))
        return sax, Dax, trial

    def _robust_step(self, comm, ea, band0, at_band=None):
        """:meth:`_step` with the bands 1 − ρ_band = ``band0`` (m,) (10⁻⁶, or
        the widest a point has needed in this step); the points that do not
        converge are solved again with the wider bands of WIDE_BANDS
        (module docstring), all at once; the narrowest that converges is
        taken; the points still failing are taken at their iterate of
        smallest backward error if it is ≤ BACKWARD_TOL (Fallbacks 4), and
        those of ``at_band`` (m,) bool also at a band b's iterate if it is
        ≤ b (Fallbacks 5).
        Returns (converged, stress, tangent, trial state, iterations, band
        1 − ρ_band used (m,))."""
        m = ea.shape[0]
        ok, sax, Dax, trial, it = self._step(comm, ea, 1.0 - band0)
        band = band0.copy()
        if np.all(ok):
            return ok, sax, Dax, trial, it, band
        best = self._last_best                          # the plain solve's iterates of smallest backward error
        # every wider band at once (one batch of the failing points per band:
        # the iterations' cost hardly grows with the batch), the narrowest wins
        w = np.flatnonzero(~ok)
        wide = np.asarray(WIDE_BANDS)
        nb = wide.size
        tried = wide[:, None] > band0[w][None, :]       # (nb, w.size): only bands wider than the failed one
        bi, wi = np.nonzero(tried)
        best_w = None
        if bi.size:
            ok_b, s_w, D_w, t_w, _ = self._step(self._take(comm, w[wi]), ea[w[wi]], 1.0 - wide[bi])
            best_w = self._last_best                    # the wide bands' iterates of smallest backward error
            ok_w = np.zeros((nb, w.size), bool)
            ok_w[bi, wi] = ok_b
            src = np.full((nb, w.size), -1)
            src[bi, wi] = np.arange(bi.size)
            pick = np.argmax(ok_w, axis=0)              # the first (narrowest) band that converged
            got = ok_w[pick, np.arange(w.size)]
            g, sg = w[got], src[pick[got], np.flatnonzero(got)]
            if g.size:
                sax[g], Dax[g], band[g] = s_w[sg], D_w[sg], wide[pick[got]]
                self._put(trial, g, self._take(t_w, sg))
                ok[g] = True
        # Fallbacks 4: the points still failing taken at the plain solve's
        # iterate of smallest backward error if it is ≤ BACKWARD_TOL; those
        # given Fallbacks 5 (at_band) if it is ≤ max(BACKWARD_TOL, their band),
        # else at a wide band's iterate if it is ≤ that band (the narrowest)
        def take_best(a, b, given, e):
            """The points a taken at the iterates ``given`` (τ, λ, S, tie) of
            backward error e on the bands b."""
            _, s_a, D_a, t_a, _ = self._step(self._take(comm, a), ea[a], 1.0 - b, given=given)
            t_a.err = e + b
            sax[a], Dax[a], band[a] = s_a, D_a, b
            self._put(trial, a, t_a)
            ok[a] = True
            self.backward_total += a.size

        on = BACKWARD_TOL > 0                           # 0 switches Fallbacks 4 (and 5) off
        lenient = np.zeros(m, dtype=bool) if at_band is None else at_band
        a = np.flatnonzero(~ok & (best[0] <= np.where(lenient, np.maximum(BACKWARD_TOL, band0), BACKWARD_TOL)) & on)
        if a.size:
            take_best(a, band0[a], tuple(x[a] for x in best[1:]), best[0][a])
        if on and best_w is not None and not np.all(ok | ~lenient):
            # Fallbacks 5: at a band b, an iterate of backward error ≤ b
            fit = (best_w[0] <= wide[bi]) & ~ok[w[wi]] & lenient[w[wi]]   # (bi.size,): attempts within their band
            if np.any(fit):
                # the narrowest fitting band of each point (attempts are ordered band-major)
                k_all = np.flatnonzero(fit)
                pts, first = np.unique(wi[k_all], return_index=True)
                k = k_all[first]
                take_best(w[pts], wide[bi[k]], tuple(x[k] for x in best_w[1:]), best_w[0][k])
        return ok, sax, Dax, trial, it, band

    def _subdivided(self, comm, e0, e1, band0):
        """The load step of m points from their state ``comm`` at the axes
        strain e0 (m, 6) to e1 along the proportional strain path
        e(s) = e0 + s (e1 − e0), s ∈ [0, 1], in sub-increments (each a load
        step of the law: one straight force leg per contact from the state
        at the previous sub-increment's end), sized by bisection: a
        sub-increment whose solve fails is halved (down to
        2^−max_subdivisions), one that converges is committed and the next
        one doubled (up to what is left).  Returns (stress, tangent of the
        last sub-increment, trial state, sub-increments (m,), the widest band
        used (m,)); each sub-increment starts from the widest band the point
        has needed so far (``band0`` (m,) at first: Fallbacks 3 within the
        step).  RuntimeError if a point fails at the smallest
        sub-increment."""
        m = e0.shape[0]
        sax = np.zeros((m, 6))
        Dax = np.zeros((m, 6, 6))
        st = self._take(comm, np.arange(m))
        st.err = np.zeros(m)                        # the largest backward error taken on the way
        done = np.zeros(m)                          # s reached
        h = np.full(m, 0.5)                         # the plain step (h = 1) has failed
        count = np.zeros(m, dtype=int)
        band = band0.copy()
        hmin = 0.5 ** self.max_subdivisions
        lenient = np.zeros(m, dtype=bool)           # points given Fallbacks 5 in this step

        def advance(w, s1, pts, ok_p, t_p, s_p, D_p, b_p):
            """Commit the sub-increment to s1 of the points w[pts] that
            converged (ok_p over pts); returns their indices."""
            g = w[pts[ok_p]]
            if g.size:
                e_before = st.err[g]
                self._put(st, g, self._take(t_p, np.flatnonzero(ok_p)))
                st.err[g] = np.maximum(st.err[g], e_before)
                sax[g], Dax[g] = s_p[ok_p], D_p[ok_p]
                done[g] = s1[pts[ok_p]]
                count[g] += 1
                band[g] = np.maximum(band[g], b_p[ok_p])
                h[g] = np.minimum(2 * h[g], 1.0)
            return g

        while True:
            w = np.flatnonzero(done < 1.0)
            if w.size == 0:
                return sax, Dax, st, count, band
            s1 = np.minimum(done[w] + h[w], 1.0)
            s1 = np.where(1.0 - s1 < 1e-12, 1.0, s1)
            ej = e0[w] + s1[:, None] * (e1[w] - e0[w])
            sub = self._take(st, w)
            ok, s_j, D_j, t_j, _, b_j = self._robust_step(sub, ej, band[w], at_band=lenient[w])
            self.subincrements_total += w.size
            band[w] = np.maximum(band[w], b_j)
            advance(w, s1, np.arange(w.size), ok, t_j, s_j, D_j, b_j)
            f = w[~ok]
            L = np.flatnonzero(~ok & ~lenient[w])
            last = L[h[w[L]] <= hmin]
            if last.size:
                # Fallbacks 5: failed at the smallest sub-increment: that
                # sub-increment again, taken within its band if need be
                j = w[last]
                ok_l, s_l, D_l, t_l, _, b_l = self._robust_step(self._take(sub, last), ej[last], band[j],
                                                                at_band=np.ones(j.size, dtype=bool))
                self.subincrements_total += j.size
                lenient[j] = True                   # and at its later sub-increments of the step
                g = advance(w, s1, last, ok_l, t_l, s_l, D_l, b_l)
                self.last_resort += g.size
                f = np.setdiff1d(f, g)
            h[f] *= 0.5
            if np.any(h[f] < hmin):
                raise RuntimeError(f"sc-array 3-D point solve did not converge in {self.max_iterations} "
                                   f"iterations, nor in sub-increments of 2^-{self.max_subdivisions} of the "
                                   f"step, at {int(np.sum(h[f] < hmin))} points")

    def integrate(self, strain):
        """Stress and consistent tangent for the total FE strain
        (6, n_el, n_qp).  Returns (stress (6, n_el, n_qp) kgf/cm²,
        D (6, 6, n_el, n_qp)) in global axes, tension positive; stores the
        trial state.

        A point whose solve does not converge in ``max_iterations`` is solved
        again with a widened band (:meth:`_robust_step`), then in bisected
        sub-increments of its step (:meth:`_subdivided`: the proportional
        strain path from the committed strain, the FE step's own path); its
        tangent is then the consistent tangent of the last sub-increment
        (module docstring, Fallbacks).  A point keeps the widest band and
        the sub-increments it has needed in this step (``step_band``,
        ``step_subdivided``) until :meth:`commit` or :meth:`revert`."""
        if self.committed is None:
            raise RuntimeError("set the initial state first (set_isotropic)")
        strain = np.asarray(strain, dtype=float)
        if strain.shape != (6, self.n_el, self.n_qp):
            raise ValueError(f"strain must have shape (6, {self.n_el}, {self.n_qp}), got {strain.shape}")
        if not np.all(np.isfinite(strain)):
            raise ValueError("strain must be finite")
        n = self.n
        comm = self.committed
        backward0 = self.backward_total
        self.last_resort = 0
        eg = np.moveaxis(strain, 0, -1).reshape(n, 6)
        ea = np.einsum("nij,nj->ni", self.Tr, eg)
        big = np.abs(ea).max(axis=1) > STRAIN_RANGE
        if np.any(big):
            i = int(np.flatnonzero(big)[0])
            raise RuntimeError(f"strain beyond the model's range |ε| ≤ {STRAIN_RANGE} at {int(big.sum())} of {n} "
                               f"points (first: point {i}, element {i // self.n_qp}, "
                               f"|ε| = {np.abs(ea[i]).max():.3g})")
        # the fallbacks each point has needed earlier in this step (Fallbacks 3)
        band0 = np.full(n, 1.0 - RHO_BAND) if self.step_band is None else self.step_band
        kept = self.step_subdivided
        if kept is None or not np.any(kept):
            ok, sax, Dax, trial, it, band = self._robust_step(comm, ea, band0)
        else:
            # the points kept in sub-increments skip the plain solve: it would
            # be thrown away, and it costs the most at the points that need
            # sub-increments (every point of a single-orientation box at failure)
            pl = np.flatnonzero(~kept)
            ok = np.zeros(n, dtype=bool)
            sax = np.zeros((n, 6))
            Dax = np.zeros((n, 6, 6))
            band = band0.copy()
            trial = self._take(comm, np.arange(n))
            it = 0
            if pl.size:
                ok[pl], sax[pl], Dax[pl], t_p, it, band[pl] = self._robust_step(self._take(comm, pl), ea[pl],
                                                                              band0[pl])
                self._put(trial, pl, t_p)
        self.last_iterations = it
        self.last_failed_plain = int(np.sum(~ok | (band > 1.0 - RHO_BAND)))
        self.last_subdivided = int(np.sum(~ok))
        if not np.all(ok):
            bad = np.flatnonzero(~ok)
            if self.max_subdivisions == 0:
                i = int(bad[0])
                raise RuntimeError(f"sc-array 3-D point solve did not converge in {self.max_iterations} "
                                   f"iterations at {bad.size} of {n} points (first: point {i}, "
                                   f"element {i // self.n_qp})")
            e0 = np.einsum("nij,nj->ni", self.Tr[bad], np.moveaxis(comm.strain, 0, -1).reshape(n, 6)[bad])
            s_b, D_b, t_b, K, band[bad] = self._subdivided(self._take(comm, bad), e0, ea[bad], band[bad])
            sax[bad], Dax[bad] = s_b, D_b
            self._put(trial, bad, t_b)
            self.last_subincrements = int(K.max())
        else:
            self.last_subincrements = 1
        self.last_widened = int(np.sum(band > 1.0 - RHO_BAND))
        self.last_band = float(band.max(initial=1.0 - RHO_BAND))
        self.last_backward = self.backward_total - backward0
        self.step_band, self.step_subdivided = band, ~ok
        sg = np.einsum("nji,nj->ni", self.Tr, sax)
        # D = Tεᵀ D_axes Tε by two batched matmuls (a three-operand einsum loops
        # over all five indices: 18× slower at 32 768 points)
        Dg = np.matmul(np.matmul(self.Tr.transpose(0, 2, 1), Dax), self.Tr)
        stress = np.moveaxis(sg.reshape(self.n_el, self.n_qp, 6), -1, 0)
        D = np.transpose(Dg.reshape(self.n_el, self.n_qp, 6, 6), (2, 3, 0, 1))
        trial.strain = strain.copy()
        self.trial = trial
        return stress, D

    # -------------------------------------------------------- accessor
    def fields(self, which="committed"):
        """Per-point arrays of the committed (or ``which="trial"``) state,
        shaped (…, n_el, n_qp):

        strain (6, …): FE strain [εxx, εyy, εzz, γyz, γxz, γxy] (tension
        positive); stress (6, …): global FE stress (kgf/cm², tension
        positive); stress_axes (6, …): the same in the array's axes;
        N (3, …): contact normal forces (kgf, compression positive);
        T (3, 2, …): tangential forces T_i (kgf, components as in the module
        docstring); delta (3, 2, …): tangential displacements δ_i (cm);
        slip, open (3, …): gross slip and open flags per contact."""
        st = self.committed if which == "committed" else self.trial
        if which not in ("committed", "trial"):
            raise ValueError(f"which must be 'committed' or 'trial', got {which!r}")
        if st is None:
            raise RuntimeError(f"no {which} state (set_isotropic / integrate first)")
        sh = (self.n_el, self.n_qp)
        n = self.n
        sax = np.zeros((n, 6))
        sax[:, :3] = -st.N / self.area
        sax[:, VOIGT_OF_SHEAR] = st.tau
        sg = np.einsum("nji,nj->ni", self.Tr, sax)
        T = self.area * st.tau[:, SHEARS_OF]                                   # (n, 3, 2)
        delta = np.real(st.contacts.delta).reshape(3, n, 2)
        return dict(
            strain=np.array(st.strain, copy=True),
            stress=np.moveaxis(sg.reshape(*sh, 6), -1, 0),
            stress_axes=np.moveaxis(sax.reshape(*sh, 6), -1, 0),
            N=st.N.T.reshape(3, *sh).copy(),
            T=np.transpose(T, (1, 2, 0)).reshape(3, 2, *sh),
            delta=np.transpose(delta, (0, 2, 1)).reshape(3, 2, *sh).copy(),
            slip=st.slip.T.reshape(3, *sh).copy(),
            open=st.open.T.reshape(3, *sh).copy(),
        )

    def history(self, which="committed"):
        """Yield-cone groups per contact (largest, mean); the numpy law never
        merges, so merges and merge errors are zero."""
        st = self.committed if which == "committed" else self.trial
        out = dict(groups_max=0, groups_mean=0.0, merges=0, merge_error=0.0, merge_error_single=0.0)
        if st is None:
            return out
        g = self.legs.groups(st.contacts)
        out.update(groups_max=int(g.max(initial=0)), groups_mean=float(g.mean()) if g.size else 0.0)
        return out
