"""What the command line prints and draws: the run's result before its
figures and only the figures its path lists, tables (not raw dicts) from
``scm`` and ``arrays``, a description in every subcommand's --help, and the
contact kernel's cold-cache notice."""
import io
import json

import pytest

from skfem_granular.app.cli import build_parser, main


def test_default_run_prints_result_first_and_draws_only_shear_curves(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    # the pure-shear path lists one figure (README: shear_curves.png)
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["shear_curves.png"]
    assert not list(tmp_path.rglob("dynamic_properties.png"))
    s = json.loads((tmp_path / "summary.json").read_text())
    assert [p.rsplit("/", 1)[-1] for p in s["figures"]] == ["shear_curves.png"]
    assert s["figure_time_s"] >= 0.0 and s["wall_time_s"] > 0.0
    # the result line comes before the figure is drawn; the total at the end
    i_res = out.index("pure-shear_s1_a0")
    i_fig = out.index("drawing the figures")
    i_tot = out.index("total wall time")
    assert i_res < i_fig < out.index("shear_curves.png") < i_tot
    assert "figures" in out[i_tot:] and "imports" in out[i_tot:]


def test_plots_false_draws_nothing(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text("[output]\nplots = false\n")
    assert main(["run", str(scene), "--out", str(tmp_path / "o")]) == 0
    assert "drawing the figures" not in capsys.readouterr().out
    assert not list((tmp_path / "o").rglob("*.png"))


@pytest.mark.parametrize("cmd", ["scm", "arrays"])
def test_scm_and_arrays_print_tables(cmd, tmp_path, capsys):
    assert main([cmd, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "np.float64" not in out and "{" not in out and "[" not in out
    lines = out.splitlines()
    rules = [i for i, l in enumerate(lines) if l and set(l) == {"-"}]
    assert rules, out
    for i in rules:                      # a header above each rule, rows as wide as the header
        head, rows = lines[i - 1], []
        for l in lines[i + 1:]:
            if not l or not l[0].isspace() and not l[0].isdigit():
                break
            rows.append(l)
        assert rows and all(len(r) == len(head) for r in rows), (head, rows)
    assert "psi" in out                  # units
    assert len(list(tmp_path.glob("*.png"))) == 4


def test_every_subcommand_has_a_description(capsys):
    parser, subs = build_parser()
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    helps = {c.dest: c.help for c in action._choices_actions}
    assert set(helps) == set(subs)
    for name, sp in subs.items():
        assert helps[name], name
        assert sp.description and len(sp.description) > 20, name
        with pytest.raises(SystemExit) as e:
            main([name, "--help"])
        assert e.value.code == 0
        assert sp.description.split()[0] in capsys.readouterr().out


def test_cold_kernel_cache_is_announced_once():
    from numba import njit
    from skfem_granular.contact import kernel

    @njit(cache=False)
    def fresh(x, i0, i1):
        return 0

    buf = io.StringIO()
    assert not kernel.cache_is_warm(fresh)
    assert kernel.announce_compile(fresh, stream=buf)
    assert "compiling the contact kernel" in buf.getvalue() and "20 s" in buf.getvalue()
    assert not kernel.announce_compile(fresh, stream=buf)          # once per process
    fresh(1.0, 0, 1)
    assert kernel.cache_is_warm(fresh)                             # compiled now
