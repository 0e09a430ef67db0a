"""Stress-uniformity maps: each element's stress against the applied stress
resolved in its axes (report Chapter 8, Figs. 62–64), as a PNG.

This is the picture a user would otherwise open ParaView for.  σ11 and σ22
are shown as ratios to the resolved applied value (1 for a uniform stress
field; > 1 where the aggregate carries more than its share).  σ12 is shown
as the excess over the resolved applied value in units of the applied shear
τ = √(((σxx − σyy)/2)² + σxy²): (σ12 − σ12,applied)/τ, 0 for a uniform field.
A ratio would blow up in elements whose resolved applied shear passes zero
(axes near the principal directions); the excess stays finite everywhere.

Conventions
-----------
* Stresses are **compression positive** throughout this module, as a full
  tensor: ``sigma_applied = (sxx, syy, sxy)`` and the element-axis stresses
  ``(sigma11, sigma22, sigma12)`` are the negatives of the FE (tension
  positive) components.  The history CSV and the VTU global fields
  (``sigma_xx``…) use FE signs, so ``sigma_applied = -(sxx, syy, sxy)`` of a
  history row.
* ``beta`` (degrees) is the angle from the global x axis to the element's
  axis 1, counter-clockwise.

Backends
--------
``"matplotlib"`` (always available, a ``PolyCollection``) or ``"pyvista"``
(the ``viz`` extra, rendered off-screen).  With recent VTK wheels (≥ 9.4)
off-screen rendering needs no X server: VTK falls back to EGL (Debian
packages ``libegl1 libegl-mesa0 libgl1-mesa-dri``) or OSMesa.  ``"auto"``
uses pyvista when it imports *and* a probe render in a child process works,
otherwise matplotlib.

Public functions: :func:`resolved_stress`, :func:`stress_ratio_fields`,
:func:`stress_map_png`, :func:`stress_map_from_vtu`,
:func:`pyvista_offscreen_available`.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from skfem_granular.fe import voigt
from skfem_granular.figures.canvas import DPI, new_figure, save

__all__ = [
    "resolved_stress",
    "stress_ratio_fields",
    "stress_map_png",
    "stress_map_from_vtu",
    "pyvista_offscreen_available",
    "read_vtu_cells",
    "RATIO_LABELS",
    "FIELD_CENTRES",
    "SMALL_DENOMINATOR",
]

#: a resolved component smaller than this fraction of max |applied component|
#: gives a NaN ratio (drawn grey) instead of a meaningless huge number
SMALL_DENOMINATOR = 1e-3

#: display labels of the fields returned by :func:`stress_ratio_fields`
RATIO_LABELS = {
    "sigma11_ratio": "σ11 / applied σ11 (resolved in element axes)",
    "sigma22_ratio": "σ22 / applied σ22 (resolved in element axes)",
    "sigma12_excess": "(σ12 − applied σ12) / τ (resolved in element axes; τ applied max shear)",
}

#: the value of each field under a uniform stress: the colour map is centred on it
FIELD_CENTRES = {"sigma11_ratio": 1.0, "sigma22_ratio": 1.0, "sigma12_excess": 0.0}

_NAN_COLOR = "#b0b0b0"


# ---------------------------------------------------------------------------
# stresses

def resolved_stress(beta_deg, sigma_applied):
    """The applied macroscopic stress resolved in each element's axes.

    beta_deg : (n,) or scalar, angle from global x to element axis 1 (CCW), degrees.
    sigma_applied : (sxx, syy, sxy), compression positive (each a scalar or
        broadcastable with ``beta_deg``).

    Returns an array (3, n) (or (3,) for a scalar β) of (s11, s22, s12)::

        s11 = c² sxx + s² syy + 2cs sxy
        s22 = s² sxx + c² syy − 2cs sxy
        s12 = −cs sxx + cs syy + (c² − s²) sxy        c = cos β, s = sin β

    i.e. R S Rᵀ with R = [[c, s], [−s, c]].
    """
    beta = np.asarray(beta_deg, dtype=float)
    sig = np.stack(np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in _as_triplet(sigma_applied)),
                                       beta)[:3])                    # (3, …)
    Ts = voigt.stress_transform(voigt.rotation_2d(beta))              # (…, 3, 3)
    return np.einsum("...ij,j...->i...", Ts, sig)


def _as_triplet(sigma_applied):
    sa = tuple(sigma_applied)
    if len(sa) != 3:
        raise ValueError(f"sigma_applied must be (sxx, syy, sxy), got {sigma_applied!r}")
    return sa


def stress_ratio_fields(beta_deg, element_axes_stress, sigma_applied, small=SMALL_DENOMINATOR):
    """Each element's axis stress against the applied stress resolved in its axes.

    beta_deg : (n_el,) degrees.
    element_axes_stress : (3, n_el) element (sigma11, sigma22, sigma12),
        compression positive.
    sigma_applied : (sxx, syy, sxy) compression positive.
    small : relative size below which a denominator counts as zero.

    Returns (n_el,) float arrays (labels in :data:`RATIO_LABELS`):

    * ``sigma11_ratio``, ``sigma22_ratio``: σ11/σ11,applied and
      σ22/σ22,applied; NaN where |resolved component| < small ·
      max(|sxx|, |syy|, |sxy|) (with a compressive mean stress this never
      happens);
    * ``sigma12_excess``: (σ12 − σ12,applied)/τ with τ the applied maximum
      shear √(((sxx − syy)/2)² + sxy²) — finite in every element, including
      those whose resolved applied shear is zero; NaN everywhere only when
      the applied stress is isotropic (τ < small · max component).
    """
    beta = np.atleast_1d(np.asarray(beta_deg, dtype=float))
    sig = np.asarray(element_axes_stress, dtype=float)
    if sig.ndim != 2 or sig.shape[0] != 3:
        raise ValueError(f"element_axes_stress must be (3, n_el), got shape {sig.shape}")
    if sig.shape[1] != beta.size:
        raise ValueError(f"{beta.size} β values but {sig.shape[1]} element stresses")
    res = resolved_stress(beta, sigma_applied)
    sa = np.asarray(_as_triplet(sigma_applied), dtype=float)
    scale = float(np.max(np.abs(sa)))
    if not np.isfinite(scale) or scale == 0.0:
        raise ValueError("sigma_applied is zero (or not finite): no ratio can be formed")
    tol = small * scale
    out = {}
    for i, name in enumerate(("sigma11_ratio", "sigma22_ratio")):
        den = res[i]
        ok = np.abs(den) >= tol
        r = np.full(beta.size, np.nan)
        np.divide(sig[i], den, out=r, where=ok)
        out[name] = r
    tau = float(np.hypot(0.5 * (sa[0] - sa[1]), sa[2]))
    out["sigma12_excess"] = (sig[2] - res[2]) / tau if tau >= tol else np.full(beta.size, np.nan)
    return out


# ---------------------------------------------------------------------------
# rendering helpers

def _prepare(points, cells, fields):
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3):
        raise ValueError(f"points must be (n, 2) or (n, 3), got shape {pts.shape}")
    pts = pts[:, :2]
    conn = np.asarray(cells)
    if conn.ndim != 2 or conn.shape[1] < 4 or not np.issubdtype(conn.dtype, np.integer):
        raise ValueError(f"cells must be an (n_el, 4) integer array (corners CCW), got {conn.dtype} {conn.shape}")
    conn = conn[:, :4]  # quad8 / quad9: corners come first
    if conn.size and (conn.min() < 0 or conn.max() >= pts.shape[0]):
        raise ValueError("cells refer to nodes outside points")
    if not fields:
        raise ValueError("no fields to draw")
    fl = {}
    for k, v in fields.items():
        a = np.asarray(v, dtype=float).ravel()
        if a.size != conn.shape[0]:
            raise ValueError(f"field {k!r} has {a.size} values for {conn.shape[0]} elements")
        fl[k] = a
    return pts, conn, fl


def _limits(values, spread, centre=1.0):
    """Colour limits symmetric about the field's uniform-stress value c: c ∓ d."""
    if spread is None:
        fin = values[np.isfinite(values)]
        d = float(np.max(np.abs(fin - centre))) if fin.size else 0.0
        d = max(d, 0.01)
    else:
        d = float(spread)
        if not d > 0:
            raise ValueError("spread must be > 0")
    return centre - d, centre + d


def _label(name):
    return RATIO_LABELS.get(name, name)


def _ascii(text):
    """VTK's default fonts have no Greek letters."""
    for a, b in (("σ", "sigma"), ("τ", "tau"), ("β", "beta"), ("°", " deg"), ("−", "-"), ("∓", "-/+")):
        text = text.replace(a, b)
    return text


def _beta_fontsize(n_el, n_panels):
    return float(np.clip(60.0 / np.sqrt(max(n_el, 1)) / max(1.0, n_panels / 3.0) + 2.0, 4.0, 11.0))


def _mpl_render(path, pts, conn, fields, title, beta, spread, cmap, dpi):
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import Normalize
    import matplotlib

    n = len(fields)
    span = np.ptp(pts, axis=0)
    aspect = float(span[1] / span[0]) if span[0] > 0 else 1.0
    w = 4.6
    fig, axes = new_figure(1, n, size=(w * n, w * aspect + 1.6), squeeze=False)
    axes = axes[0]
    cm = matplotlib.colormaps[cmap].with_extremes(bad=_NAN_COLOR)
    verts = pts[conn]
    cent = verts.mean(axis=1)
    fs = _beta_fontsize(conn.shape[0], n)
    for ax, (name, vals) in zip(axes, fields.items()):
        lo, hi = _limits(vals, spread, FIELD_CENTRES.get(name, 1.0))
        pc = PolyCollection(verts, array=np.ma.masked_invalid(vals), cmap=cm,
                            norm=Normalize(lo, hi), edgecolors="k", linewidths=0.6)
        ax.add_collection(pc)
        ax.set_xlim(pts[:, 0].min(), pts[:, 0].max())
        ax.set_ylim(pts[:, 1].min(), pts[:, 1].max())
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        fin = vals[np.isfinite(vals)]
        rng = f"min {fin.min():.3g}, max {fin.max():.3g}" if fin.size else "all undefined"
        nnan = int(np.sum(~np.isfinite(vals)))
        ax.set_title(f"{name}\n{rng}" + (f", {nnan} undefined (grey)" if nnan else ""), fontsize=9)
        cb = fig.colorbar(pc, ax=ax, orientation="horizontal", fraction=0.06, aspect=30)
        cb.set_label(_label(name), fontsize=8)
        if beta is not None:
            for (x, y), b in zip(cent, beta):
                ax.text(x, y, f"{b:.0f}°", ha="center", va="center", fontsize=fs)
    if title:
        fig.suptitle(title)
    return save(fig, path, dpi=dpi, bbox_inches="tight")


def _pv_render(path, pts, conn, fields, title, beta, spread, cmap, panel_px):
    import pyvista as pv

    n = len(fields)
    p3 = np.column_stack([pts, np.zeros(len(pts))])
    faces = np.column_stack([np.full(len(conn), 4), conn]).ravel()
    span = np.ptp(pts, axis=0)
    aspect = float(span[1] / span[0]) if span[0] > 0 else 1.0
    wpx = int(panel_px)
    hpx = int(panel_px * aspect / 0.72)
    ctr = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    # parallel scale = half the viewport height in world units; the mesh takes
    # the middle ~72 % of the height (title above, colour bar below)
    scale = 1.04 * max(0.5 * span[1] / 0.72, 0.5 * span[0] * hpx / wpx / 0.92)
    cent = np.column_stack([pts[conn].mean(axis=1), np.full(len(conn), 0.01)])
    fs = int(round(_beta_fontsize(conn.shape[0], n) * panel_px / 330.0))
    with pv.vtk_verbosity("off") if hasattr(pv, "vtk_verbosity") else _nullcontext():
        pl = pv.Plotter(off_screen=True, shape=(1, n), window_size=(wpx * n, hpx), border=False)
        try:
            for j, (name, vals) in enumerate(fields.items()):
                pl.subplot(0, j)
                mesh = pv.PolyData(p3, faces)
                key = name.replace("/", "_")
                mesh.cell_data[key] = vals
                lo, hi = _limits(vals, spread, FIELD_CENTRES.get(name, 1.0))
                pl.add_mesh(mesh, scalars=key, cmap=cmap, clim=(lo, hi), nan_color=_NAN_COLOR,
                            show_edges=True, edge_color="black", line_width=1.5, lighting=False,
                            scalar_bar_args=dict(title=_ascii(_label(name)), vertical=False, position_x=0.1,
                                                 position_y=0.03, width=0.8, height=0.08,
                                                 title_font_size=max(10, panel_px // 40),
                                                 label_font_size=max(9, panel_px // 45),
                                                 color="black", fmt="%.3g"))
                fin = vals[np.isfinite(vals)]
                rng = f"min {fin.min():.3g}, max {fin.max():.3g}" if fin.size else "all undefined"
                nnan = int(np.sum(~np.isfinite(vals)))
                if nnan:
                    rng += f", {nnan} undefined (grey)"
                head = (title + "\n") if (title and j == 0) else ("\n" if title else "")
                pl.add_text(_ascii(f"{head}{name}: {rng}"), position="upper_left",
                            font_size=max(7, panel_px // 70), color="black")
                if beta is not None:
                    pl.add_point_labels(cent, [f"{b:.0f}" for b in beta], font_size=max(fs, 6),
                                        text_color="black", shape=None, show_points=False,
                                        always_visible=True, justification_horizontal="center",
                                        justification_vertical="center")
                pl.enable_parallel_projection()
                fy = ctr[1] - 0.08 * scale
                pl.camera.focal_point = (ctr[0], fy, 0.0)
                pl.camera.position = (ctr[0], fy, 10.0 * max(span.max(), 1e-12))
                pl.camera.up = (0.0, 1.0, 0.0)
                pl.camera.parallel_scale = scale
                pl.reset_camera_clipping_range()
            pl.set_background("white")
            pl.screenshot(str(path))
        finally:
            pl.close()
    return path


class _nullcontext:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


_PV_PROBE = None
_PROBE_CODE = (
    "import pyvista as pv\n"
    "pl = pv.Plotter(off_screen=True, window_size=(32, 32))\n"
    "pl.add_mesh(pv.Plane())\n"
    "img = pl.screenshot(return_img=True)\n"
    "pl.close()\n"
    "assert img.shape[0] == 32 and img.shape[1] == 32\n"
    "print('OK')\n"
)


def pyvista_offscreen_available(timeout=60.0) -> bool:
    """True if pyvista imports and can render off-screen here.

    The probe renders a plane in a child process (an OpenGL context failure
    can abort the interpreter rather than raise), once per session.
    """
    global _PV_PROBE
    if _PV_PROBE is None:
        try:
            import pyvista  # noqa: F401
        except Exception:
            _PV_PROBE = False
            return False
        try:
            r = subprocess.run([sys.executable, "-c", _PROBE_CODE], capture_output=True, text=True,
                               timeout=timeout, env=dict(os.environ))
            _PV_PROBE = r.returncode == 0 and "OK" in r.stdout
        except Exception:
            _PV_PROBE = False
    return _PV_PROBE


def stress_map_png(path, points, cells, fields, title=None, backend="auto", beta=None,
                   spread=None, cmap="coolwarm", dpi=DPI, panel_px=700):
    """Write one PNG with one panel per field: elements coloured by the value,
    colour map centred on the field's uniform-stress value c (:data:`FIELD_CENTRES`:
    1 for the ratios, 0 for the σ12 excess; 1 for other names), limits c ∓ d,
    outlines drawn, NaN grey.

    path : output PNG path.
    points : (n_nodes, 2) node coordinates (a third column is ignored).
    cells : (n_el, 4) corner node indices, counter-clockwise (extra columns,
        e.g. quad8 mid-side nodes, are ignored).
    fields : {name: (n_el,)} e.g. from :func:`stress_ratio_fields`.
    title : figure title.
    backend : "auto" (pyvista if it renders off-screen, else matplotlib),
        "pyvista" or "matplotlib".
    beta : optional (n_el,) element angles, degrees, printed in each element.
    spread : half-width d of the colour range; default per panel,
        max |value − c| over the finite values (at least 0.01).
    cmap : diverging colour map name (default "coolwarm").
    dpi : matplotlib resolution; panel_px : pyvista panel width in pixels.

    Returns ``(Path(path), backend_used)``.
    """
    pts, conn, fl = _prepare(points, cells, fields)
    b = None if beta is None else np.asarray(beta, dtype=float).ravel()
    if b is not None and b.size != conn.shape[0]:
        raise ValueError(f"beta has {b.size} values for {conn.shape[0]} elements")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if backend == "auto":
        backend = "pyvista" if pyvista_offscreen_available() else "matplotlib"
    if backend == "pyvista":
        _pv_render(path, pts, conn, fl, title, b, spread, cmap, panel_px)
    elif backend == "matplotlib":
        _mpl_render(path, pts, conn, fl, title, b, spread, cmap, dpi)
    else:
        raise ValueError(f"backend must be 'auto', 'pyvista' or 'matplotlib', got {backend!r}")
    return path, backend


# ---------------------------------------------------------------------------
# from a run's output

_QUADS = ("quad", "quad8", "quad9")


def read_vtu_cells(vtu_path):
    """(points (n, 2), cells (n_el, 4), cell_data {name: (n_el,) or (n_el, k)})
    of the quadrilateral cells of a VTU (meshio)."""
    import meshio

    m = meshio.read(str(vtu_path))
    blocks = [i for i, cb in enumerate(m.cells) if cb.type in _QUADS]
    if not blocks:
        raise ValueError(f"{vtu_path}: no quadrilateral cells (found {[cb.type for cb in m.cells]})")
    cells = np.concatenate([np.asarray(m.cells[i].data)[:, :4] for i in blocks])
    cd = {}
    for k, per_block in m.cell_data.items():
        cd[k] = np.concatenate([np.asarray(per_block[i]) for i in blocks])
    return np.asarray(m.points)[:, :2], cells, cd


def stress_map_from_vtu(vtu_path, png_path, sigma_applied=None, title=None, backend="auto",
                        show_beta=True, **kwargs):
    """Stress-uniformity PNG from a VTU written by a run (``solution_NNNNN.vtu``;
    take the last one for the last converged step).

    The VTU's cell data ``beta``, ``sigma11_axes_compression``,
    ``sigma22_axes_compression``, ``sigma12_axes_compression`` are read as
    written by :mod:`skfem_granular.app.run` (kgf/cm²): all three compression
    positive (the element tensor in its own axes), like ``sigma_applied``.
    Files of earlier versions, whose names lack ``_compression`` (same
    values), are read too.

    sigma_applied : (sxx, syy, sxy) compression positive, i.e. minus the
        history row's (sxx, syy, sxy).  None: the area-weighted mean of the
        VTU's global element stresses ``sigma_xx, sigma_yy, sigma_xy`` (FE
        signs, negated) — by the average-stress theorem equal to the applied
        stress of a converged step with traction boundaries.
    title : default "<file name>: σ applied = (…)".
    show_beta : print each element's β in it.
    kwargs : passed to :func:`stress_map_png` (spread, cmap, dpi, panel_px).

    Returns ``(Path(png_path), backend_used, fields)``.
    """
    pts, cells, cd = read_vtu_cells(vtu_path)
    axes = [k + "_compression" if k + "_compression" in cd else k
            for k in ("sigma11_axes", "sigma22_axes", "sigma12_axes")]
    missing = [k for k in ("beta", *axes) if k not in cd]
    if missing:
        raise KeyError(f"{vtu_path}: cell data {missing} missing (have {sorted(cd)})")
    beta = np.asarray(cd["beta"], dtype=float).ravel()
    sax = np.stack([np.asarray(cd[k], dtype=float).ravel() for k in axes])
    if sigma_applied is None:
        if not all(k in cd for k in ("sigma_xx", "sigma_yy", "sigma_xy")):
            raise KeyError(f"{vtu_path}: no sigma_applied given and no global stress cell data to average")
        area = _quad_areas(pts, cells)
        g = [np.asarray(cd[k], dtype=float).ravel() for k in ("sigma_xx", "sigma_yy", "sigma_xy")]
        sigma_applied = tuple(-float(np.sum(a * area) / np.sum(area)) for a in g)
    sa = tuple(float(v) for v in _as_triplet(sigma_applied))
    fields = stress_ratio_fields(beta, sax, sa)
    if title is None:
        title = f"{Path(vtu_path).name}: applied (σxx, σyy, σxy) = ({sa[0]:.4g}, {sa[1]:.4g}, {sa[2]:.4g}) comp.+"
    out, used = stress_map_png(png_path, pts, cells, fields, title=title, backend=backend,
                               beta=beta if show_beta else None, **kwargs)
    return out, used, fields


def _quad_areas(pts, cells):
    v = pts[cells[:, :4]]
    x, y = v[..., 0], v[..., 1]
    return 0.5 * np.abs(np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1))
