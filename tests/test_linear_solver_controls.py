"""Every linear solver under every control (the one linear-solve stack): a
strain-controlled path through the peak gives the same peak τ with the
direct SuperLU solve and with GMRES preconditioned by an earlier tangent's
factors (both solve the Newton correction to the forcing term; Newton
converges to 1e-8, so the peaks agree to the bisection-free sampling of the
same path), the summary names the solver that ran, and the stability
monitors still report det K and the critical mode with a solver that keeps
no LU of the current tangent."""
import pytest

from skfem_granular.app.run import run_scene


def _run(control, solver):
    scene = {"medium": {"name": "medium2"},
             "loading": {"path": "pure-shear", "sigma0": 1.0, "alpha": 30.0, "control": control,
                         "linear_solver": solver},
             "output": {"plots": False}}
    s, _ = run_scene(scene)
    return s["runs"][0]


@pytest.mark.parametrize("control", ["strain", "arc-length"])
def test_strain_and_arc_length_control_honour_the_linear_solver(control):
    a, b = _run(control, "splu"), _run(control, "gmres")
    assert a["linear_solver"] == "splu" and b["linear_solver"] == "gmres+splu"
    fa, fb = a["failure"], b["failure"]
    assert fa["peak_passed"] and fb["peak_passed"]
    assert fb["tau"] == pytest.approx(fa["tau"], rel=1e-6)
    assert fb["gamma"] == pytest.approx(fa["gamma"], rel=1e-6)
    # the monitors work with both: det K starts positive and changes sign past the limit
    for f in (fa, fb):
        assert f["det_sign"][0] == 1 and set(f["det_sign"]) <= {-1, 1}
    assert fa["det_sign"] == fb["det_sign"]


def test_stress_control_names_its_solver():
    a, b = _run("stress", "splu"), _run("stress", "bicgstab")
    assert a["linear_solver"] == "splu" and b["linear_solver"] == "bicgstab+splu"
    assert b["failure"]["ratio"] == pytest.approx(a["failure"]["ratio"], abs=2 * 1e-3 * a["failure"]["ratio"])


def test_the_nested_dissection_solver_is_a_scene_choice_and_changes_nothing():
    """`linear_solver = "splu-nd"` (what 'auto' picks above 10 000 free DOFs)
    in a scene: the strain-controlled peak equals SuperLU's own ordering's to
    1e-6, with the same det-sign sequence (det(P K Pᵀ) = det K)."""
    a, b = _run("strain", "splu"), _run("strain", "splu-nd")
    assert b["linear_solver"] == "splu-nd"
    assert b["failure"]["tau"] == pytest.approx(a["failure"]["tau"], rel=1e-6)
    assert b["failure"]["det_sign"] == a["failure"]["det_sign"]
