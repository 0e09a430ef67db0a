"""Cross-check: the sc array stiffness (Eqs. 18–21) from the closed form
against the contact law driven with small increments (issue: arrays)."""
import numpy as np
import pytest

from skfem_granular import QUARTZ_TABLE3
from skfem_granular.packings.regular_arrays import stiffness
from skfem_granular.contact import make_law


@pytest.mark.parametrize("law", ["yield-cone", "mdr"])
@pytest.mark.parametrize("sig", [(1.0, 1.0, 1.0), (0.7, 1.3, 2.1)])
def test_sc_stiffness_from_contact_law(law, sig):
    M, R = QUARTZ_TABLE3, 0.37           # R must drop out
    S = stiffness("sc", sig, M)
    sig = np.array(sig)
    N = 4 * R * R * sig                  # contact forces along the three axes
    lw = make_law(law, M, R, substeps=1, **({"springs": 4000, "N_max": 2 * N} if law == "mdr" else {}))
    s = lw.initial_state(3, N)
    # normal: a small approach increment (central difference of N(α))
    h = 1e-7 * s.alpha
    sp, _ = lw.displacement_step(s, s.alpha + h, s.delta)
    sm, _ = lw.displacement_step(s, s.alpha - h, s.delta)
    kn = (sp.N - sm.N) / (2 * h)
    D = kn * 2 * R / (4 * R * R)         # dσii/dεii, εii = α/(2R)
    np.testing.assert_allclose(D, np.diag(S)[:3], rtol=1e-6)
    # shear 12: one tangential force dT on contacts 1 and 2 in series,
    # dγ12 = (dδ1 + dδ2)/(2R), dσ12 = dT/(4R²); dT = 1e-7 fN keeps the
    # Mindlin nonlinearity (relative dT/(6fN)) below 1e-7
    dT = 1e-7 * 0.5 * N.min()
    st = lw.force_step(s, N, np.array([[dT, 0.0], [dT, 0.0], [dT, 0.0]]))
    dd = st.delta[:, 0]
    for (i, j), k in (((0, 1), 3), ((0, 2), 4), ((1, 2), 5)):
        G = (dT / (4 * R * R)) / ((dd[i] + dd[j]) / (2 * R))
        # mdr's elastic H0 counts whole springs: relative error up to
        # 1/(springs·a/x_max) = 1/(4000·2^{-1/3}) = 3.1e-4 per contact
        assert G == pytest.approx(S[k, k], rel=1e-6 if law == "yield-cone" else 3.2e-4)
