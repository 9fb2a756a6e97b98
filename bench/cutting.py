"""Benchmark: implicit-plane cut and iso-contour of a 256³ float32 distance field, ours next to
scikit-image's marching cubes and PyVista (VTK) in the same run, same data.

    .venv/bin/python bench/cutting.py [--n 256] [--repeat 3] [--markdown docs/bench-cutting.md]

A second table (skip it with ``--no-unstructured``) times unstructured grids, ours next to PyVista on
the same generated cells: iso-contour and plane cut of 512,000 curvilinear, jittered, independently
numbered hexahedra and of 1,053,696 tetrahedra (triangle counts of both), and probing 1,000 points in
10^6 hexahedra and in those tetrahedra (max value difference relative to the data range), once with
each library's cell index already built and once with the index built inside the timed run (a fresh
dataset each run).

A third table (skip it with ``--no-selection``) times selection on a 160³ image of 14 Gaussian blobs, ours
next to PyVista: threshold with the one-vertex and all-vertex criteria (image input, and the one-vertex
selection as unstructured input), connected components of the all-vertex selection (vertex connectivity,
``connectivity``) and a 110³ VOI (``extract_subset``), as a view and copied; the run stops if a cell,
component or point count differs from VTK's (or the threshold counts from numpy's on the mask).

Times are the best of ``--repeat`` runs after one warm-up run (so numba compilation / cache loading
is excluded). Quality columns for the sphere: triangle count, surface area (exact 4πR²), max |
|v − c| − R | over the vertices.
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from splatview.algorithms.core.datasets import ImageData
from splatview.algorithms.extract.contour import isosurface, marching_cubes
from splatview.algorithms.extract.cutting import cut
from splatview.algorithms.extract.implicit import Plane


def best_of(fn, repeat):
    fn()  # warm-up (numba compile / cache load, VTK pipeline setup)
    ts = []
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t)
    return min(ts), out


def mesh_quality(verts, faces, center, radius):
    v = np.asarray(verts, np.float64)
    f = np.asarray(faces)
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()
    err = np.abs(np.linalg.norm(v - center, axis=1) - radius).max() if len(v) else float("nan")
    return len(f), area, err


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=256)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--markdown", help="also write the table (with machine info) to this file")
    ap.add_argument("--no-unstructured", action="store_true", help="skip the unstructured-grid table")
    ap.add_argument("--no-selection", action="store_true", help="skip the threshold / components / VOI table")
    args = ap.parse_args(argv)
    n = args.n
    center = np.array([n / 2 - 0.7, n / 2 + 0.1, n / 2 - 1.3])
    radius = 0.39 * n
    x = np.arange(n, dtype=np.float32)
    d = np.sqrt((x[:, None, None] - center[0]) ** 2 + (x[None, :, None] - center[1]) ** 2
                + (x[None, None, :] - center[2]) ** 2) - radius
    d = np.asfortranarray(d.astype(np.float32))
    img = ImageData((n, n, n), point_data={"d": d})
    plane = (0.3, 0.5, 0.81, -0.3 * center[0] - 0.5 * center[1] - 0.81 * center[2])
    rows = []

    def add(name, task, t, verts=None, faces=None, quality=True, note=""):
        q = mesh_quality(verts, faces, center, radius) if quality and verts is not None else None
        ntri = len(faces) if faces is not None else None
        rows.append((name, task, t, ntri, q, note))

    # ours
    t, m = best_of(lambda: isosurface(img, "d", 0.0), args.repeat)
    add("splatview isosurface (TriangleMesh + attribute)", "iso-contour", t, m.points, m.faces)
    t, r = best_of(lambda: marching_cubes(d, 0.0), args.repeat)
    add("splatview marching_cubes kernel (index space)", "iso-contour", t, None, r[0], quality=False)
    t, m = best_of(lambda: cut(img, Plane(*plane)), args.repeat)
    add("splatview cut(Plane) (φ eval + contour + attribute)", "plane cut", t, m.points, m.faces, quality=False)

    # scikit-image
    try:
        from skimage.measure import marching_cubes as skmc

        t, (vv, ff, _, _) = best_of(lambda: skmc(d, 0.0), args.repeat)
        add("scikit-image marching_cubes (lewiner)", "iso-contour", t, vv, ff)
    except ImportError:
        rows.append(("scikit-image", "iso-contour", None, None, None, "not installed"))

    # PyVista / VTK
    try:
        import pyvista as pv

        g = pv.ImageData(dimensions=(n, n, n))
        g.point_data["d"] = d.reshape(-1, order="F")
        for method in ("flying_edges", "contour", "marching_cubes"):
            t, s = best_of(lambda: g.contour([0.0], scalars="d", method=method), args.repeat)
            fz = s.faces.reshape(-1, 4)[:, 1:] if s.n_cells else np.zeros((0, 3), int)
            add(f"PyVista contour(method={method!r})", "iso-contour", t, np.asarray(s.points), fz)
        nrm = np.array(plane[:3])
        t, s = best_of(lambda: g.slice(normal=nrm, origin=center), args.repeat)
        add("PyVista slice (vtkCutter, plane)", "plane cut", t, None, np.zeros((s.n_cells, 3)), quality=False)
        pvnote = f"pyvista {pv.__version__}, vtk {pv.vtk_version_info}"
    except ImportError as exc:
        rows.append(("PyVista", "—", None, None, None, f"not installed ({exc})"))
        pvnote = "pyvista not installed"

    import numba
    import skimage

    hdr = ("| implementation | task | time (s) | triangles | area / 4πR² − 1 | max ‖v−c‖−R |\n"
           "|---|---|---:|---:|---:|---:|")
    lines = [hdr]
    for name, task, t, ntri, q, note in rows:
        ts = "—" if t is None else f"{t:.4f}"
        tri = "—" if ntri is None else f"{ntri}"
        if q:
            a = f"{q[1] / (4 * np.pi * radius ** 2) - 1:+.2e}"
            e = f"{q[2]:.4f}"
        else:
            a = e = "—"
        lines.append(f"| {name}{' (' + note + ')' if note else ''} | {task} | {ts} | {tri} | {a} | {e} |")
    table = "\n".join(lines)
    cpu = "unknown"
    try:
        for ln in open("/proc/cpuinfo"):
            if ln.startswith("model name"):
                cpu = ln.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    machine = (f"{n}³ float32 sphere distance field (R = {radius:g}, off-grid center), best of {args.repeat} "
               f"after one warm-up (numba compile excluded).\n"
               f"Machine: {cpu}, {os.cpu_count()} logical cores (shared), Python {platform.python_version()}, "
               f"numpy {np.__version__}, numba {numba.__version__}, scikit-image {skimage.__version__}, {pvnote}.")
    print(machine)
    print()
    print(table)
    if not args.no_unstructured:
        ut = unstructured_table(args.repeat)
        print()
        print(ut)
        table = f"{table}\n\nUnstructured grids (same run, best of {args.repeat} after a warm-up):\n\n{ut}"
    if not args.no_selection:
        st = selection_table(args.repeat)
        print()
        print(st)
        table = f"{table}\n\nSelection and VOI of a 160³ image with blobs (same run, best of {args.repeat} after a " \
                f"warm-up):\n\n{st}"
    if args.markdown:
        Path(args.markdown).write_text(
            f"# Cutting / contouring benchmark\n\n`bench/cutting.py`\n\n{machine}\n\n{table}\n")
    return 0


# ----------------------------------------------------------------------------- unstructured grids

#: even permutations of a tet's corners (same tet, same orientation, numbered from another corner)
_EVEN_TET = np.array([[0, 1, 2, 3], [1, 2, 0, 3], [2, 0, 1, 3], [1, 0, 3, 2], [0, 3, 1, 2], [3, 1, 0, 2],
                      [2, 3, 0, 1], [3, 0, 2, 1], [0, 2, 3, 1], [3, 2, 1, 0], [1, 3, 2, 0], [2, 1, 3, 0]])


def _hex_rotations():
    """The 24 rotations of the cube as permutations of VTK hexahedron corners."""
    import itertools

    from splatview.algorithms.core.cells import HEX_CORNERS

    lut = {tuple(c): i for i, c in enumerate(HEX_CORNERS)}
    out = []
    for axes in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3), int)
            for r, c in enumerate(axes):
                m[r, c] = signs[r]
            if round(np.linalg.det(m)) == 1:
                out.append([lut[tuple(((m @ (c - 0.5)) + 0.5).round().astype(int))] for c in HEX_CORNERS])
    return np.array(out)


def curvilinear_cells(n: int, kind: str = "hexahedron", seed: int = 0):
    """n³ cells of a warped, jittered curvilinear grid over [0, 1]³, independently numbered: points and
    cells shuffled, every hexahedron numbered from a random corner (one of the cube's 24 rotations),
    every tet from a random corner (even permutations); ``kind="tetra"`` splits each hex into 6 tets.
    Returns (points (N, 3) float32, cells (C, 8 or 4) int64, f (N,) float32: a wavy distance field)."""
    from splatview.algorithms.core.cells import grid_cells
    from splatview.algorithms.core.tets import HEX_TETS

    rng = np.random.default_rng(seed)
    ax = np.linspace(0.0, 1.0, n + 1)
    X = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3, order="F")
    P = X + 0.04 * np.sin(2 * np.pi * X[:, [1, 2, 0]]) + rng.uniform(-0.2, 0.2, X.shape) / n
    _, cells = grid_cells((n + 1,) * 3)
    if kind == "tetra":
        cells = cells[:, HEX_TETS].reshape(-1, 4)
    perm = rng.permutation(len(P))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(P))
    P, cells = P[perm], inv[cells]
    sym = _hex_rotations() if kind == "hexahedron" else _EVEN_TET
    cells = np.take_along_axis(cells, sym[rng.integers(0, len(sym), len(cells))], axis=1)
    cells = cells[rng.permutation(len(cells))]
    f = np.linalg.norm(P - 0.5, axis=1) + 0.03 * np.sin(11 * P[:, 0])
    return P.astype(np.float32), cells, f.astype(np.float32)


def best_of_fresh(make, fn, repeat):
    """Like :func:`best_of`, each run on a fresh object from ``make()`` (built outside the timing), so
    whatever a library caches on its input (our cell locator) is rebuilt inside each timed run."""
    fn(make())
    ts = []
    out = None
    for _ in range(repeat):
        obj = make()
        t = time.perf_counter()
        out = fn(obj)
        ts.append(time.perf_counter() - t)
    return min(ts), out


def unstructured_table(repeat: int = 3, n_contour: int = 80, n_probe: int = 100, n_tet: int = 56,
                       n_queries: int = 1000) -> str:
    """Contour, plane cut and probe of curvilinear hexahedra and of tetrahedra, ours next to PyVista
    (VTK) on the same generated grids in the same run. Returns the markdown table."""
    from splatview.algorithms.core.datasets import PointCloud, UnstructuredGrid
    from splatview.algorithms.extract.probe import probe

    try:
        import pyvista as pv
    except ImportError as exc:
        return f"PyVista not installed ({exc}): no unstructured rows"
    rows = []
    rng = np.random.default_rng(7)
    plane = (0.3, 0.5, 0.81)
    pn = np.array(plane) / np.linalg.norm(plane)
    origin = np.array([0.5, 0.5, 0.5])

    def grids(P, cells, f, name):
        ug = UnstructuredGrid.from_cells(P, {name: cells}, {"f": f})
        ct = pv.CellType.HEXAHEDRON if name == "hexahedron" else pv.CellType.TETRA
        g = pv.UnstructuredGrid({ct: cells}, P.astype(np.float64))
        g.point_data["f"] = f
        return ug, g

    def ntri(s):
        return s.triangulate().n_cells if s.n_cells else 0

    def surface_rows(label, ug, g, iso):
        t0, m = best_of(lambda: isosurface(ug, "f", iso), repeat)
        t1, s = best_of(lambda: g.contour([iso], scalars="f"), repeat)
        rows.append((f"iso-contour of {label}", t0, t1, f"{m.n_faces:,} / {ntri(s):,} triangles"))
        phi = Plane(*pn, -float(pn @ origin))
        t0, m = best_of(lambda: cut(ug, phi), repeat)
        t1, s = best_of(lambda: g.slice(normal=pn, origin=origin, generate_triangles=True), repeat)
        rows.append((f"plane cut of {label} (`slice`)", t0, t1, f"{m.n_faces:,} / {ntri(s):,} triangles"))

    def probe_rows(label, P, cells, f, name):
        ug, g = grids(P, cells, f, name)
        q = rng.uniform(0.02, 0.98, (n_queries, 3)).astype(np.float32)
        pc = PointCloud(q)
        pq = pv.PolyData(q.astype(np.float64))
        rngf = float(f.max() - f.min())
        t0, o = best_of(lambda: probe(ug, pc), repeat)
        t1, s = best_of(lambda: pq.sample(g), repeat)
        a, va = o.point_data["f"], o.point_data["valid"].astype(bool)
        b, vb = np.asarray(s.point_data["f"]), np.asarray(s.point_data["vtkValidPointMask"]).astype(bool)
        both = va & vb
        diff = float(np.abs(a[both] - b[both]).max()) / rngf if both.any() else float("nan")
        note = f"{int(va.sum())} / {int(vb.sum())} inside, max diff {diff:.1e} of the range"
        rows.append((f"probe {n_queries:,} points in {label}, index cached", t0, t1, note))
        t0, _ = best_of_fresh(lambda: UnstructuredGrid.from_cells(P, {name: cells}, {"f": f}),
                              lambda u: probe(u, pc), repeat)

        def fresh_pv():
            ct = pv.CellType.HEXAHEDRON if name == "hexahedron" else pv.CellType.TETRA
            gg = pv.UnstructuredGrid({ct: cells}, P.astype(np.float64))
            gg.point_data["f"] = f
            return gg

        t1, _ = best_of_fresh(fresh_pv, lambda gg: pq.sample(gg), repeat)
        rows.append((f"probe {n_queries:,} points in {label}, index built in the run", t0, t1, ""))

    P, cells, f = curvilinear_cells(n_contour, "hexahedron", seed=1)
    ug, g = grids(P, cells, f, "hexahedron")
    surface_rows(f"{len(cells):,} hexahedra ({n_contour}³ curvilinear, independently numbered)", ug, g, 0.3)
    del ug, g
    P, cells, f = curvilinear_cells(n_probe, "hexahedron", seed=2)
    probe_rows(f"{len(cells):,} hexahedra ({n_probe}³ curvilinear)", P, cells, f, "hexahedron")
    P, cells, f = curvilinear_cells(n_tet, "tetra", seed=3)
    label = f"{len(cells):,} tetrahedra ({n_tet}³ hexes × 6, independently numbered)"
    ug, g = grids(P, cells, f, "tetra")
    surface_rows(label, ug, g, 0.3)
    del ug, g
    probe_rows(label, P, cells, f, "tetra")

    lines = ["| work | splatview (s) | VTK / PyVista (s) | ratio | ours / VTK |", "|---|---:|---:|---:|---|"]
    for name, t0, t1, note in rows:
        lines.append(f"| {name} | {t0:.4f} | {t1:.4f} | {t0 / t1:.2f} | {note} |")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- selection and VOI


def blob_image(n: int = 160, seed: int = 5, blobs: int = 14):
    """An n³ ImageData whose point scalar ``f`` is a sum of ``blobs`` Gaussian blobs (random centres and
    widths): a threshold at 0.085 keeps about 30 % of the cells of 160³ in 5 pieces."""
    from splatview.algorithms.core.datasets import ImageData

    rng = np.random.default_rng(seed)
    x = np.linspace(0, 1, n, dtype=np.float32)
    f = np.zeros((n, n, n), np.float32, order="F")
    for _ in range(blobs):
        c = rng.uniform(0.1, 0.9, 3).astype(np.float32)
        s = np.float32(rng.uniform(0.07, 0.16))
        g = [np.exp(-((x - c[a]) / s) ** 2) for a in range(3)]
        f += g[0][:, None, None] * g[1][None, :, None] * g[2][None, None, :]
    return ImageData((n, n, n), point_data={"f": f})


def selection_table(repeat: int = 3, n: int = 160, lo: float = 0.085, voi: int = 110) -> str:
    """Threshold (one-vertex and all-vertex criteria, image and unstructured input), connected components
    of a selection and a VOI of an n³ image with several blobs, ours next to PyVista (VTK) on the same data
    in the same run; cell and component counts are checked against numpy / VTK. Returns the markdown
    table."""
    from splatview.algorithms.extract.cutting import extract_brick
    from splatview.algorithms.extract.selection import connected_components, select_cells

    try:
        import pyvista as pv
    except ImportError as exc:
        return f"PyVista not installed ({exc}): no selection rows"
    img = blob_image(n)
    f = img.point_data["f"]
    inr = f >= lo
    corners = [inr[a:a + n - 1, b:b + n - 1, c:c + n - 1] for a in (0, 1) for b in (0, 1) for c in (0, 1)]
    want = {"any": int(np.logical_or.reduce(corners).sum()), "all": int(np.logical_and.reduce(corners).sum())}
    g = pv.ImageData(dimensions=(n, n, n))
    g.point_data["f"] = f.reshape(-1, order="F")
    rows = []

    def check(what, ours, vtk, numpy_count=None):
        ok = ours == vtk and (numpy_count is None or ours == numpy_count)
        if not ok:
            raise SystemExit(f"{what}: splatview {ours}, VTK {vtk}, numpy {numpy_count}")
        return f"{ours:,} cells" if "component" not in what else f"{ours} components"

    sel = {}
    for crit, label in (("any", "one-vertex"), ("all", "all-vertex")):
        t0, ours = best_of(lambda: select_cells(img, "f", lo=lo, criterion=crit), repeat)
        t1, vtk = best_of(lambda: g.threshold(lo, scalars="f", method="upper", all_scalars=crit == "all"), repeat)
        note = check(f"threshold {crit}", ours.n_cells, vtk.n_cells, want[crit])
        rows.append((f"threshold a {n}³ image, {label} criterion", t0, t1, note))
        sel[crit] = (ours, vtk)
    ours_any, vtk_any = sel["any"]
    t0, ours = best_of(lambda: select_cells(ours_any, "f", lo=lo, criterion="all"), repeat)
    t1, vtk = best_of(lambda: vtk_any.threshold(lo, scalars="f", method="upper", all_scalars=True), repeat)
    note = check("threshold unstructured", ours.n_cells, vtk.n_cells, want["all"])
    rows.append((f"threshold the {ours_any.n_cells:,} hexahedra of the one-vertex selection, all-vertex", t0, t1,
                 note))
    ours_all, vtk_all = sel["all"]
    t0, comp = best_of(lambda: connected_components(ours_all, "vertex"), repeat)
    t1, reg = best_of(lambda: vtk_all.connectivity("all"), repeat)
    nc = int(comp.cell_data["component"].max()) + 1
    sizes_ours = np.sort(np.bincount(comp.cell_data["component"]))
    sizes_vtk = np.sort(np.bincount(np.asarray(reg.cell_data["RegionId"])))
    if not np.array_equal(sizes_ours, sizes_vtk):
        raise SystemExit(f"component sizes differ: splatview {sizes_ours}, VTK {sizes_vtk}")
    note = check("components", nc, len(sizes_vtk))
    rows.append(("connected components of the all-vertex selection (vertex connectivity; `connectivity`)",
                 t0, t1, note))
    a = (n - voi) // 2
    ext = (a, a + voi - 1)
    for copy in (False, True):
        t0, b = best_of(lambda: extract_brick(img, ext, ext, ext, copy=copy), repeat)
        t1, s = best_of(lambda: g.extract_subset(ext * 3), repeat)
        if tuple(b.dims) != tuple(s.dimensions) or not np.array_equal(
                b.point_data["f"].reshape(-1, order="F"), np.asarray(s.point_data["f"])):
            raise SystemExit(f"VOI differs: {b.dims} vs {s.dimensions}")
        how = "copy=True" if copy else "a view"
        rows.append((f"extract a {voi}³ VOI ({how}; `extract_subset`)", t0, t1, f"{b.n_points:,} points"))
    lines = ["| work | splatview (s) | VTK / PyVista (s) | ratio | ours = VTK |", "|---|---:|---:|---:|---|"]
    for name, t0, t1, note in rows:
        lines.append(f"| {name} | {t0:.4f} | {t1:.4f} | {t0 / t1:.2f} | {note} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
