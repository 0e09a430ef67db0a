"""Robustness of the 3-D sc-array cell's point solve (fe/cells/sc_array_3d.py):
every point of a seeded batch of random mixed-shear increments from random
histories converges (plain Newton, then a widened band, then bisected
sub-increments of the proportional strain path), the stresses stay
admissible (|T_i| ≤ f N_i, Eq. 9), and the work done over closed strain
cycles is non-negative (the law dissipates, report Eqs. 9–17)."""
import itertools
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from skfem_granular.fe.cells import ArrayElementMaterial3D
from skfem_granular.fe.cells import sc_array_3d as sc
from skfem_granular.fe.cells.sc_array_3d import STRAIN_RANGE, ElementState3D
from skfem_granular.contact import hertz
from skfem_granular.contact.yield_cone import YieldConeState
from skfem_granular.materials import QUARTZ_1964
from skfem_granular.packings import regular_arrays as ra

MAT = QUARTZ_1964
GT = float(ra.threshold_strain("sc", 1.0, MAT))          # γ_t at σ0 = 1 kgf/cm²


def _cell(n_el, seed=11, **kw):
    return ArrayElementMaterial3D(Rotation.random(n_el, random_state=seed).as_matrix(), 1, material=MAT, **kw)


def _increment(rng, e0, shear, normal):
    """A random mixed strain increment from the isotropic strain e0 (6, n_el,
    1): normal deviates times ``shear`` γ_t in the three shears and times
    ``normal`` |ε0| in the three normal strains."""
    d = np.zeros_like(e0)
    d[3:] = rng.normal(size=(3,) + e0.shape[1:]) * shear * GT
    d[:3] = rng.normal(size=(3,) + e0.shape[1:]) * normal * abs(e0[0, 0, 0])
    return d


def _admissible(cell):
    fl = cell.fields()
    T = np.sqrt(np.sum(fl["T"] ** 2, axis=1))                               # (3, n_el, n_qp)
    return np.all(T <= cell.f * fl["N"] * (1 + 1e-12) + 1e-300)


def test_random_history_batch_converges_everywhere():
    """200 points × 20 random steps of 0.4 γ_t: no point solve fails, some
    need the fallbacks (the plain solve alone fails at ~1 % of them), every
    committed state is admissible."""
    n_el = 200
    cell = _cell(n_el)
    e0 = cell.set_isotropic(1.0)
    rng = np.random.default_rng(1)
    eps = e0.copy()
    fallback = 0
    for _ in range(20):
        d = _increment(rng, e0, 0.4, 0.05)
        eps = eps + d
        cell.integrate(eps)
        fallback += cell.last_failed_plain
        cell.commit()
        assert _admissible(cell)
    assert fallback > 0


def test_a_point_keeps_its_fallbacks_until_the_step_ends():
    """Fallbacks 3: a point that needed sub-increments (or a wider band) at
    one iterate of a step is solved so at the later iterates of the step,
    where the plain solve would converge, and only those points differ from
    a fresh integration there; revert and commit forget it.  Found in the
    seeded batch of the first test: a step whose full increment needs
    sub-increments at some point, and whose 0.7 × increment needs none.
    The kept points are not given the plain solve again."""
    n_el = 200
    cell = _cell(n_el)
    e0 = cell.set_isotropic(1.0)
    rng = np.random.default_rng(1)
    eps = e0.copy()
    for _ in range(20):
        d = _increment(rng, e0, 0.4, 0.05)
        fresh, _ = cell.integrate(eps + 0.7 * d)
        plain = cell.last_failed_plain == 0
        cell.revert()
        cell.integrate(eps + d)
        if plain and cell.last_subdivided > 0:
            break
        cell.revert()
        eps = eps + d
        cell.integrate(eps)
        cell.commit()
    else:
        pytest.fail("no step of the batch needs sub-increments at its full increment only")
    sub, band = cell.step_subdivided.copy(), cell.step_band.copy()
    kept = np.flatnonzero(sub | (band > band.min()))
    sizes = []                                           # the batches the point solve is given
    robust = cell._robust_step
    cell._robust_step = lambda comm, ea, band0, **kw: sizes.append(ea.shape[0]) or robust(comm, ea, band0, **kw)
    again, _ = cell.integrate(eps + 0.7 * d)            # a later iterate of the same step
    del cell._robust_step
    # the points kept in sub-increments skip the plain solve (it would be thrown away)
    assert sizes[0] == cell.n - int(sub.sum()) and sum(sizes[1:]) >= int(sub.sum())
    assert cell.last_subdivided == int(sub.sum()) > 0 and cell.last_failed_plain == kept.size
    assert np.array_equal(cell.step_subdivided, sub) and np.all(cell.step_band >= band)
    diff = np.abs(again - fresh).max(axis=0)[:, 0] / cell.f          # (n_el,), relative to f σ0
    others = np.setdiff1d(np.arange(n_el), kept)
    assert diff[others].max() == 0.0
    # the partitioned path differs (first order in the sub-increment: 1e-3 f σ0 here; round-off 1e-13)
    assert diff[np.flatnonzero(sub)].max() > 1e-5
    cell.revert()
    assert cell.step_band is None and cell.step_subdivided is None
    np.testing.assert_array_equal(cell.integrate(eps + 0.7 * d)[0], fresh)
    cell.commit()
    assert cell.step_band is None
    cell.integrate(eps + 0.7 * d)
    assert cell.last_failed_plain == 0


def test_sub_increments_converge_along_the_proportional_strain_path():
    """A step solved in K equal sub-increments of its proportional strain
    path (as the fallback does) is K load steps of the law, K straight force
    legs per contact instead of one: the law is path dependent, so the result
    depends on K, and converges (first order, the differences of successive
    halvings shrink by about 2) to the continuous strain path's as K grows."""
    n_el = 30
    out = {}
    for K in (1, 2, 4, 8):
        cell = _cell(n_el, seed=2)
        e0 = cell.set_isotropic(1.0)
        rng = np.random.default_rng(4)
        eps = e0.copy()
        for step in range(4):
            d = _increment(rng, e0, 0.3, 0.03)
            if step == 3:
                for j in range(1, K):
                    cell.integrate(eps + j / K * d)
                    cell.commit()
            eps = eps + d
            sig, _ = cell.integrate(eps)
            cell.commit()
        out[K] = sig
    f_sigma = cell.f * 1.0
    d = [np.abs(out[2 * K] - out[K]).max() / f_sigma for K in (1, 2, 4)]
    assert d[0] > 1e-3
    assert d[0] > 1.4 * d[1] > 1.4 ** 2 * d[2]


@pytest.mark.parametrize("amp", [0.2, 1.5])
def test_closed_strain_cycles_dissipate(amp):
    """∮ σ·dε ≥ 0 over a closed strain path (a random mixed shear and normal
    excursion and back along another path) at every point: the Hertz normals
    are elastic, the contacts' tangential work is dissipated by slip."""
    n_el = 40
    cell = _cell(n_el, seed=5)
    e0 = cell.set_isotropic(1.0)
    rng = np.random.default_rng(7)
    a = np.zeros_like(e0)
    b = np.zeros_like(e0)
    a[3:] = rng.normal(size=(3, n_el, 1)) * amp * GT
    b[3:] = rng.normal(size=(3, n_el, 1)) * amp * GT
    a[:3] = rng.normal(size=(3, n_el, 1)) * 0.05 * abs(e0[0, 0, 0])
    b[:3] = rng.normal(size=(3, n_el, 1)) * 0.05 * abs(e0[0, 0, 0])
    corners = [e0, e0 + a, e0 + a + b, e0 + b, e0]         # a closed quadrilateral in strain space
    m = 24
    path = [c0 + s * (c1 - c0) for c0, c1 in itertools.pairwise(corners) for s in np.arange(1, m + 1) / m]
    sig_prev, _ = cell.integrate(e0)
    cell.commit()
    eps_prev = e0
    W = np.zeros((n_el, 1))
    for eps in path:
        sig, _ = cell.integrate(eps)
        cell.commit()
        W += np.sum(0.5 * (sig + sig_prev) * (eps - eps_prev), axis=0)
        sig_prev, eps_prev = sig, eps
    np.testing.assert_allclose(cell.fields()["strain"], e0, atol=0)
    # the trapezoidal rule is exact to O(1/m²) on the elastic part: bound it by
    # the work of one leg times (1/m)²
    scale = np.abs(np.sum(sig * (e0 + a - e0), axis=0)) / m ** 2
    assert np.all(W >= -scale)
    assert np.mean(W) > 0


def test_bad_max_subdivisions():
    for bad in (-1, 21, 1.5, True):
        with pytest.raises(ValueError, match="max_subdivisions"):
            _cell(1, max_subdivisions=bad)


def test_a_strain_beyond_the_models_range_is_refused_before_any_solve():
    """The arrays keep their geometry (small strain): a strain component
    beyond STRAIN_RANGE at any point raises RuntimeError (the FE line search
    backtracks it) before any point is solved, naming the range; a shear of
    20 γ_t (gross slip in one of the three arrays; the others' normal strains
    grow with it) and one just inside the range are solved."""
    cell = _cell(3)
    e0 = cell.set_isotropic(1.0)
    e = e0.copy()
    e[5] = 0.1 * STRAIN_RANGE                     # γxy = 20 γ_t
    cell.integrate(e)
    assert cell.fields("trial")["slip"].any()
    cell.revert()
    done = cell.iterations_total
    largest = np.abs(cell.Tr[1] @ e[:, 1, 0]).max()        # element 1's largest component in its array's axes
    e[:, 1] *= 1.01 * STRAIN_RANGE / largest
    with pytest.raises(RuntimeError, match=r"range \|ε\| ≤ 0\.1 at 1 of 3 points \(first: point 1, element 1"):
        cell.integrate(e)
    assert cell.iterations_total == done
    e[:, 1] *= 0.99 / 1.01                                  # just inside
    cell.integrate(e)


def _steep_band_point(**kw):
    """A point found in a random 6³ box near failure (tests/data): its
    contact 3's force turns at nearly constant |T| (|T|/fN = 0.95), so every
    small move is nearly tangent to the top group of its law's circles, and
    the law's δ(T) changes steeply across a band far narrower than a Newton
    step (module docstring, Fallbacks 4).  Returns (cell with that committed
    state, kept in sub-increments as it was there, target strain
    (6, 1, 1)); identity orientation, axes = global."""
    return _recorded_point("cell3d_steep_band_point.npz", 1e-6, **kw)


def _recorded_point(name, band, **kw):
    """The recorded point of tests/data/``name`` (its committed state, target
    axes strain), kept in sub-increments on the band ``band`` as it was."""
    z = np.load(Path(__file__).parent / "data" / name)
    cell = ArrayElementMaterial3D(np.eye(3)[None], 1, material=MAT, **kw)
    cell.set_isotropic(1.0)
    contacts = YieldConeState(*(z["contact_" + k] for k in ("N", "alpha", "T", "delta", "Q", "m", "lo", "hi", "ng",
                                                            "slip", "st")))
    cell.committed = ElementState3D(contacts=contacts, strain=z["e0"].reshape(6, 1, 1).copy(),
                                    **{k: z["point_" + k].copy() for k in ("N", "tau", "slip", "limit", "tie", "open",
                                                                           "lam")})
    # it was kept in sub-increments from an earlier iterate of its step (Fallbacks 3)
    cell.step_band, cell.step_subdivided = np.full(1, band), np.ones(1, dtype=bool)
    return cell, z["e1"].reshape(6, 1, 1).copy()


def _compatibility_residual(cell, e1):
    """Σ P_iᵀ δ_i − 2Rγ of the committed state (cm), recomputed from the
    contacts' end displacements, and the elastic slip max fN/H0 (cm)."""
    st = cell.committed
    delta = st.contacts.delta.reshape(3, 2)                                  # contact i, its two shears
    R = np.zeros(3)
    for i in range(3):
        for a in range(2):
            R[sc.SHEARS_OF[i, a]] += delta[i, a]
    R -= 2 * cell.R * e1[sc.VOIGT_OF_SHEAR, 0, 0]
    N = st.N[0]
    return R, np.max(cell.f * N / hertz.tangential_stiffness(N, MAT, cell.R))


def test_a_point_cycling_at_a_band_edge_is_taken_within_its_band(monkeypatch):
    """A point of a random 8³ box near its peak under strain control
    (tests/data): contact 1 sits on the edge of the band 10⁻³ it was kept
    on, and its Newton cycles between joining S (the band's force, a jump of
    10⁻³ fN: residual 2.6·10⁻³ cm) and leaving it (5·10⁻⁸ cm), failing even
    in sub-increments of 2⁻¹⁰ of its step.  Fallbacks 5 (at the band, for a
    point failing at the smallest sub-increment): the step completes at an
    iterate whose backward error is above BACKWARD_TOL (the rule for the
    default band could not take it) and within the band
    (a force error ≤ 10⁻³ fN, the band's own class); the forces are
    admissible; the report names it; with Fallbacks 4 and 5 off it fails."""
    cell, e1 = _recorded_point("cell3d_band_edge_point.npz", 1e-3)
    cell.integrate(e1)
    bound = cell.stress_error()                # what the Newton solver is told (its residual floor)
    cell.commit()
    assert _admissible(cell)
    rep = cell.point_solve_report()
    assert rep["points_backward"] >= 1 and rep["points_subdivided_max"] == 1
    assert rep["points_at_band"] == 1 and rep["backward_tol"] == pytest.approx(1e-3)      # Fallbacks 5, reported
    R, slip = _compatibility_residual(cell, e1)
    assert sc.BACKWARD_TOL * slip < np.abs(R).max() <= 1e-3 * slip
    # the stress error bound covers the backward error taken (a force error
    # ≤ e f N per contact) and the band's own b f N, and stays in the band's class
    fN = cell.f * cell.committed.N.max()
    assert bound.shape == (6, 1, 1) and np.all(bound == bound[0])
    assert np.sqrt(6) * (np.abs(R).max() / slip + 1e-3) * fN / cell.area <= bound[0, 0, 0] \
        <= np.sqrt(6) * 2e-3 * fN / cell.area
    monkeypatch.setattr(sc, "BACKWARD_TOL", 0.0)
    cell, e1 = _recorded_point("cell3d_band_edge_point.npz", 1e-3, max_subdivisions=4)
    with pytest.raises(RuntimeError, match="nor in sub-increments of 2\\^-4"):
        cell.integrate(e1)


def test_a_point_cycling_at_a_steep_band_of_the_law_is_taken_at_its_backward_error(monkeypatch):
    """The point's Newton cycles with its compatibility residual at ~10⁻⁶ of
    the elastic slip; without Fallbacks 4 it fails even in sub-increments of
    2⁻¹⁰ of its step (|Δε| = 3·10⁻⁶, 0.7 % of γ_t; checked here to 2⁻⁴,
    each level costs a solve).  With it the step
    completes, and the stress is the law's exact response (one force leg)
    to a strain within BACKWARD_TOL · fN/H0 of the one asked: the
    compatibility residual Σ P_iᵀ δ_i − 2Rγ of the result, recomputed from
    the contacts' end displacements, is within that bound; the forces are
    admissible."""
    cell, e1 = _steep_band_point()
    before = cell.point_solve_report()
    cell.integrate(e1)
    assert cell.backward_total >= 1 and cell.last_subdivided == 1
    cell.commit()
    assert _admissible(cell)
    # the committed state's fallbacks reach the run's report (summary.json point_solve)
    rep = cell.point_solve_report()
    assert rep["steps"] == before["steps"] + 1 and rep["steps_with_fallbacks"] == before["steps_with_fallbacks"] + 1
    assert rep["points_subdivided_max"] == 1 and rep["subincrements_max"] > 1
    assert rep["points_backward"] >= before["points_backward"] + 1 and rep["backward_tol"] == sc.BACKWARD_TOL
    R, slip = _compatibility_residual(cell, e1)                               # slip: the elastic slip fN/H0, cm
    assert np.abs(R).max() <= sc.BACKWARD_TOL * slip
    # the same point without Fallbacks 4 fails
    monkeypatch.setattr(sc, "BACKWARD_TOL", 0.0)
    cell, e1 = _steep_band_point(max_subdivisions=4)
    with pytest.raises(RuntimeError, match="nor in sub-increments of 2\\^-4"):
        cell.integrate(e1)
