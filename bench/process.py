"""Benchmark: grid processing on triangle meshes, ours next to fast-simplification, PyVista (VTK), Open3D,
pymeshlab and trimesh in the same run, on the same meshes — one table.

    .venv/bin/python bench/process.py [--quick] [--only qem,cluster,...] [--mesh bunny,fandisk]
                                      [--markdown OUT.md] [--max-memory GIB]

Meshes: the Stanford bunny and fandisk of the shared data folder (``stanford-bunny.obj``, ``fandisk.obj``;
a missing one is reported and skipped). The bunny's 1,113 unreferenced vertices are dropped first so
that every tool gets the same input (VTK's Loop filter refuses unreferenced points). Sections
(``--only``):

* ``qem``         quadric decimation to 10% of the faces: ours ``qem_arrays``, fast-simplification,
  PyVista ``decimate`` (vtkQuadricDecimation), Open3D ``simplify_quadric_decimation``, pymeshlab
  ``meshing_decimation_quadric_edge_collapse`` (its defaults);
* ``cluster``     vertex clustering at a cell of diagonal / 64: ours ``cluster_arrays`` (weighted mean and
  quadric placement), Open3D
  ``simplify_vertex_clustering``, pymeshlab ``meshing_decimation_clustering``;
* ``floating``    floating-cell clustering with the radius found (bisection) to give the face count of our
  uniform clustering at diagonal / 64 — the paper's claim is that floating cells err less at equal size;
  and uniform clustering with the cell found to give the face count of floating cells at radius
  diagonal / 64;
* ``decimate``    vertex-removal decimation to 10%: ours ``decimate_arrays`` and PyVista ``decimate_pro``
  (topology preserved, as ours);
* ``envelope``    simplification envelopes at epsilon = 0.5% of the diagonal: our face count, then the
  QEM tools at that face count; the Hausdorff columns say who stays within epsilon (``--quick``: fandisk
  only);
* ``progressive`` progressive mesh: the build, the LOD cursor's move from the full mesh to 10% and back
  (time per move), quality of the 10% level;
* ``loop``        Loop subdivision x 2 (bunny only): ours ``loop_arrays`` (positions only, and with the
  stencil), PyVista ``subdivide(2, "loop")``, pymeshlab ``meshing_surface_subdivision_loop`` (threshold 0:
  every edge), Open3D ``subdivide_loop``
  (6 s; left out with ``--quick``);
* ``smooth``      on fandisk (closed, sharp creases): 100 iterations of Laplacian (k = 0.5) and Taubin
  (k = 0.5, ours mu default; trimesh lamb = nu = 0.5, its defaults; Open3D its defaults), ours cotangent
  and curvature-weighted; trimesh ``filter_laplacian`` (volume constraint off: a plain Laplacian) and
  ``filter_taubin``, Open3D ``filter_smooth_laplacian`` and ``filter_smooth_taubin``. Extra: the volume
  change (divergence theorem) and the mean dihedral angle of the creases (input edges above 30 degrees)
  relative to the input's;
* ``remesh``      isotropic remeshing of the bunny and fandisk at L = 1% of the diagonal, 10 iterations: ours
  ``remesh_arrays`` and pymeshlab ``meshing_isotropic_explicit_remeshing``; extra: mean edge / L and the
  share of triangles with a minimum angle of at least 30 degrees.

Quality: Chamfer and Hausdorff distances to the input
(:func:`splatview.algorithms.reconstruct.metrics.compare`, exact point-to-triangle, fractions of the
input's bounding-box diagonal) and boundary edges / non-manifold edges / non-manifold vertices
(:func:`~splatview.algorithms.reconstruct.metrics.mesh_metrics`; the bunny has 223 boundary edges).
Times: every operation of ours runs once on a small sphere before the table (numba compiles or loads
its cache there, untimed). Each call is then made once; if that took over 1 s it is the time reported,
else the best of 5 further runs (``--quick``: 1). Conversions to and from each library's mesh type are
outside the timer. "× best anchor" is ours over the fastest anchor of the same row group. The address
space is capped (``--max-memory``, default 60% of the RAM) so that a runaway call fails its row with a
MemoryError instead of ending the run. An operation of ours that is not in the library yet prints "not
available"; a tool that is missing or fails prints its reason. The anchors are benchmark oracles
(the ``bench`` extra), never dependencies of splatview.
"""
from __future__ import annotations

import argparse
import importlib
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"
MESHES = {"bunny": "stanford-bunny.obj", "fandisk": "fandisk.obj"}
SECTIONS = ("qem", "cluster", "floating", "decimate", "envelope", "progressive", "loop", "smooth", "remesh")
COLUMNS = ("mesh", "operation", "tool", "s", "× best anchor", "faces", "Chamfer", "Hausdorff", "open/nm-e/nm-v",
           "extra", "note")
SLOW = 1.0                 # a call over this many seconds is timed once
ENVELOPE_EPS = 0.005       # fraction of the diagonal


class NA(Exception):
    """A cell that could not be measured (the reason is printed)."""


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text[:100]


def _fmt_time(t) -> str:
    if t is None:
        return "—"
    return f"{t:.4f}" if t < 0.1 else f"{t:.3f}" if t < 10 else f"{t:.1f}"


# ----------------------------------------------------------------------------- context and timing


class Ctx:
    """One input mesh and the run's settings."""

    def __init__(self, name: str, v: np.ndarray, f: np.ndarray, quick: bool):
        self.name, self.v, self.f, self.quick = name, v, f, quick
        self.diag = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
        self.repeat = 1 if quick else 5
        self.samples = 20_000 if quick else 100_000
        self.rows: list[dict] = []


def _best(run, repeat: int, setup=None):
    """Call ``run(setup())`` once untimed, then keep the best of ``repeat`` timed calls (one when slow)."""
    arg = setup() if setup else None
    t = time.perf_counter()
    out = run(arg)
    first = time.perf_counter() - t
    if first > SLOW:
        return out, first
    best = np.inf
    for _ in range(repeat):
        arg = setup() if setup else None
        t = time.perf_counter()
        out = run(arg)
        best = min(best, time.perf_counter() - t)
    return out, best


def _ours(module: str, name: str):
    """One of our functions, or NA("not available") while it is not in the library."""
    try:
        mod = importlib.import_module(f"splatview.algorithms.mesh.{module}")
    except ImportError as exc:
        raise NA(f"not available ({_reason(exc)})") from None
    fn = getattr(mod, name, None)
    if fn is None:
        raise NA(f"not available ({module}.{name} missing)")
    return fn


def _clean(v, f) -> tuple[np.ndarray, np.ndarray]:
    v = np.asarray(v, np.float64)
    f = np.asarray(f, np.int64).reshape(-1, 3)
    used = np.unique(f)
    remap = np.full(len(v), -1, np.int64)
    remap[used] = np.arange(len(used))
    return v[used], remap[f]


def _quality(ctx: Ctx, vf) -> dict:
    from splatview.algorithms.reconstruct.metrics import compare, mesh_metrics

    v, f = _clean(*vf)
    if len(f) == 0:
        raise NA("no triangles")
    c = compare((v, f), (ctx.v, ctx.f), samples=ctx.samples, seed=1)
    m = mesh_metrics((v, f))
    return {"faces": len(f), "chamfer": c["chamfer"], "hausdorff": c["hausdorff"],
            "topo": f"{m['boundary_edges']}/{m['nonmanifold_edges']}/{m['nonmanifold_vertices']}"}


def _row(ctx: Ctx, op: str, tool: str, run, *, setup=None, to_vf=None, extra=None, quality=True,
         note: str = "") -> dict:
    """Time one tool on one operation and measure its result; failures only blank the row's cells."""
    row = {"mesh": ctx.name, "op": op, "tool": tool, "note": note}
    ctx.rows.append(row)
    print(f"  {ctx.name}: {op}: {tool} ...", file=sys.stderr, flush=True)
    try:
        out, dt = _best(run, ctx.repeat, setup)
    except NA as exc:
        row["err"] = str(exc)
        return row
    except Exception as exc:  # noqa: BLE001 - any failure only blanks its cells
        row["err"] = f"failed ({_reason(exc)})"
        return row
    row["s"] = dt
    row["out"] = out
    try:
        vf = to_vf(out) if to_vf else out
        row["vf"] = vf
        if quality:
            row.update(_quality(ctx, vf))
        if extra is not None:
            row["extra"] = extra(vf)
    except Exception as exc:  # noqa: BLE001 - any failure only blanks its cells
        row["qerr"] = _reason(exc)
    return row


# ----------------------------------------------------------------------------- the anchors' mesh types


def _o3d_mesh(v, f):
    import open3d as o3d
    return o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(v), o3d.utility.Vector3iVector(f.astype(np.int32)))


def _o3d_vf(m):
    return np.asarray(m.vertices), np.asarray(m.triangles)


def _pv_mesh(v, f):
    import pyvista as pv
    cells = np.hstack([np.full((len(f), 1), 3, np.int64), f]).ravel()
    return pv.PolyData(v.copy(), cells)


def _pv_vf(m):
    m = m.triangulate()
    return np.asarray(m.points, np.float64), np.asarray(m.faces).reshape(-1, 4)[:, 1:]


def _pml_set(v, f):
    import pymeshlab
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=v, face_matrix=f.astype(np.int32)))
    return ms


def _pml_vf(ms):
    m = ms.current_mesh()
    return m.vertex_matrix(), m.face_matrix()


def _pml():
    import pymeshlab
    return pymeshlab


def _qem_anchors(ctx: Ctx, op: str, n_faces: int, note: str = "", extra=None) -> None:
    v, f = ctx.v, ctx.f
    red = 1.0 - n_faces / len(f)

    def fs(_):
        import fast_simplification
        return fast_simplification.simplify(v, f.astype(np.int32), target_count=n_faces)

    _row(ctx, op, "fast-simplification", fs, note=note, extra=extra)
    _row(ctx, op, "PyVista", lambda m: m.decimate(red), setup=lambda: _pv_mesh(v, f), to_vf=_pv_vf, note=note,
         extra=extra)
    _row(ctx, op, "Open3D", lambda m: m.simplify_quadric_decimation(target_number_of_triangles=n_faces),
         setup=lambda: _o3d_mesh(v, f), to_vf=_o3d_vf, note=note, extra=extra)
    _row(ctx, op, "pymeshlab", lambda ms: (ms.meshing_decimation_quadric_edge_collapse(targetfacenum=n_faces), ms)[1],
         setup=lambda: _pml_set(v, f), to_vf=_pml_vf, note=note, extra=extra)


# ----------------------------------------------------------------------------- sections


def sec_qem(ctx: Ctx) -> None:
    n = int(round(0.1 * len(ctx.f)))
    op = "quadric decimation to 10%"

    def ours(_):
        r = _ours("qem", "qem_arrays")(ctx.v, ctx.f, target=0.1)
        return r.vertices, r.faces

    _row(ctx, op, "ours", ours)
    _qem_anchors(ctx, op, n)


def _uniform(ctx: Ctx, cell: float, placement: str = "mean"):
    return _ours("cluster", "cluster_arrays")(ctx.v, ctx.f, cell=cell, placement=placement)[:2]


def _floating(ctx: Ctx, radius: float):
    return _ours("cluster", "floating_cluster_arrays")(ctx.v, ctx.f, radius=radius)[:2]


def _match(fn, n_faces: int, scale: float) -> float:
    """The scale (cell or radius) at which ``fn(scale)`` gives about ``n_faces`` faces (bisection; faces fall
    as the scale grows)."""
    lo, hi = scale / 4, scale * 4
    best, gap = scale, np.inf
    for _ in range(30):
        mid = np.sqrt(lo * hi)
        k = len(fn(mid)[1])
        if abs(k - n_faces) < gap:
            best, gap = mid, abs(k - n_faces)
        if k == n_faces:
            break
        lo, hi = (mid, hi) if k > n_faces else (lo, mid)
    return best


def sec_cluster(ctx: Ctx) -> None:
    cell = ctx.diag / 64
    op = "vertex clustering, cell diag/64"
    _row(ctx, op, "ours", lambda _: _uniform(ctx, cell), note="importance-weighted mean per cell")
    _row(ctx, op, "ours quadric", lambda _: _uniform(ctx, cell, "quadric"),
         note="quadric-optimal point per cell (Lindstrom), clamped to the cell")
    _row(ctx, op, "Open3D", lambda m: m.simplify_vertex_clustering(voxel_size=cell),
         setup=lambda: _o3d_mesh(ctx.v, ctx.f), to_vf=_o3d_vf, note="plain mean per voxel")

    def pml(ms):
        ms.meshing_decimation_clustering(threshold=_pml().PureValue(cell))
        return ms

    _row(ctx, op, "pymeshlab", pml, setup=lambda: _pml_set(ctx.v, ctx.f), to_vf=_pml_vf)


def sec_floating(ctx: Ctx) -> None:
    try:
        target = len(_uniform(ctx, ctx.diag / 64)[1])
        r = _match(lambda s: _floating(ctx, s), target, ctx.diag / 64)
    except NA as exc:
        ctx.rows.append({"mesh": ctx.name, "op": "floating-cell clustering", "tool": "ours", "err": str(exc)})
        return
    op = "floating cells vs uniform, equal faces"
    _row(ctx, op, "ours floating", lambda _: _floating(ctx, r),
         note=f"radius {r / ctx.diag * 64:.3f} diag/64, matched to uniform at diag/64 ({target} faces)")
    _row(ctx, op, "ours uniform", lambda _: _uniform(ctx, ctx.diag / 64), note="cell diag/64")
    target = len(_floating(ctx, ctx.diag / 64)[1])
    cell = _match(lambda s: _uniform(ctx, s), target, ctx.diag / 64)
    _row(ctx, op, "ours floating", lambda _: _floating(ctx, ctx.diag / 64), note="radius diag/64")
    _row(ctx, op, "ours uniform", lambda _: _uniform(ctx, cell),
         note=f"cell {cell / ctx.diag * 64:.3f} diag/64, matched to floating at diag/64 ({target} faces)")


def sec_decimate(ctx: Ctx) -> None:
    op = "vertex-removal decimation to 10%"

    def ours(_):
        r = _ours("decimate", "decimate_arrays")(ctx.v, ctx.f, target=0.1)
        return r[0], r[1]

    _row(ctx, op, "ours", ours, note="topology kept")
    _row(ctx, op, "PyVista", lambda m: m.decimate_pro(0.9, preserve_topology=True),
         setup=lambda: _pv_mesh(ctx.v, ctx.f), to_vf=_pv_vf, note="decimate_pro, preserve_topology")


def sec_envelope(ctx: Ctx) -> None:
    eps = ENVELOPE_EPS * ctx.diag
    op = f"envelope eps={ENVELOPE_EPS:.1%} diag, equal faces"
    if ctx.quick and ctx.name == "bunny":
        ctx.rows.append({"mesh": ctx.name, "op": op, "tool": "ours envelope", "err": "left out with --quick"})
        return

    def ours(_):
        r = _ours("envelope", "envelope_arrays")(ctx.v, ctx.f, eps, target=0.01)
        return r[0], r[1]

    row = _row(ctx, op, "ours envelope", ours, note="as few faces as the envelope allows (target 1%)")
    if "vf" not in row:
        return
    n = len(row["vf"][1])

    def ours_qem(_):
        r = _ours("qem", "qem_arrays")(ctx.v, ctx.f, faces=n)
        return r.vertices, r.faces

    _row(ctx, op, "ours QEM", ours_qem)
    _qem_anchors(ctx, op, n)


def sec_progressive(ctx: Ctx) -> None:
    op = "progressive mesh"
    n10 = int(round(0.1 * len(ctx.f)))
    row = _row(ctx, op, "ours build", lambda _: _ours("progressive", "progressive_mesh")((ctx.v, ctx.f)),
               to_vf=lambda pm: pm.at_faces(n10), note="quality: the level closest to 10% faces")
    pm = row.get("out")
    if pm is None:
        return
    cur = pm.cursor()
    for label, a, b in (("ours LOD full -> 10%", pm.n_faces_max, n10), ("ours LOD 10% -> full", n10, pm.n_faces_max)):
        best = np.inf
        for _ in range(ctx.repeat + 1):
            cur.move_to(a)
            t = time.perf_counter()
            vf = cur.move_to(b)
            best = min(best, time.perf_counter() - t)
        r = {"mesh": ctx.name, "op": op, "tool": label, "s": best, "note": "LodCursor.move_to, incremental",
             "faces": len(vf[1])}
        ctx.rows.append(r)


def sec_loop(ctx: Ctx) -> None:
    if ctx.name != "bunny":
        return
    op = "Loop subdivision x2"

    def ours(stencil):
        def run(_):
            r = _ours("subdivide", "loop_arrays")(ctx.v, ctx.f, levels=2, stencil=stencil)
            return r[0], r[1]
        return run

    _row(ctx, op, "ours", ours(False), note="positions only, as the anchors")
    _row(ctx, op, "ours + stencil", ours(True), note="also the sparse stencil that maps every attribute")
    _row(ctx, op, "PyVista", lambda m: m.subdivide(2, "loop"), setup=lambda: _pv_mesh(ctx.v, ctx.f), to_vf=_pv_vf)

    def pml(ms):
        ms.meshing_surface_subdivision_loop(iterations=2, threshold=_pml().PureValue(0.0))
        return ms

    _row(ctx, op, "pymeshlab", pml, setup=lambda: _pml_set(ctx.v, ctx.f), to_vf=_pml_vf, note="threshold 0")
    if ctx.quick:
        ctx.rows.append({"mesh": ctx.name, "op": op, "tool": "Open3D", "err": "left out with --quick (about 6 s)"})
        return
    _row(ctx, op, "Open3D", lambda m: m.subdivide_loop(number_of_iterations=2),
         setup=lambda: _o3d_mesh(ctx.v, ctx.f), to_vf=_o3d_vf)


def _volume(v, f) -> float:
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _smooth_extra(ctx: Ctx):
    from splatview.algorithms.mesh.common import dihedral_angles, edge_table

    table = edge_table(ctx.f, len(ctx.v))
    d0 = dihedral_angles(ctx.v, ctx.f, table)
    crease = d0 > 30.0
    vol0 = _volume(ctx.v, ctx.f)

    def extra(vf):
        v, f = np.asarray(vf[0], np.float64), np.asarray(vf[1], np.int64)
        if f.shape != ctx.f.shape or not np.array_equal(f, ctx.f):       # anchors may renumber
            return f"volume {(_volume(v, f) / vol0 - 1):+.2%}"
        d = dihedral_angles(v, f, table)
        return f"volume {(_volume(v, f) / vol0 - 1):+.2%}, creases {np.nanmean(d[crease]) / d0[crease].mean():.0%}"

    return extra, int(crease.sum()), float(d0[crease].mean())


def sec_smooth(ctx: Ctx) -> None:
    if ctx.name != "fandisk":
        return
    extra, n_crease, mean_crease = _smooth_extra(ctx)
    note = f"creases: mean dihedral of the {n_crease} input edges above 30° ({mean_crease:.0f}°), kept share"

    def ours(method, **kw):
        def run(_):
            kw.setdefault("iterations", 100)
            return _ours("smoothing", "smooth_arrays")(ctx.v, ctx.f, method=method, **kw), ctx.f
        return run

    def tm():
        import trimesh
        return trimesh.Trimesh(ctx.v.copy(), ctx.f.copy(), process=False)

    def tm_vf(m):
        return np.asarray(m.vertices), np.asarray(m.faces)

    def tri_lap(m):
        import trimesh.smoothing
        return trimesh.smoothing.filter_laplacian(m, lamb=0.5, iterations=100, volume_constraint=False)

    def tri_taubin(m):
        import trimesh.smoothing
        return trimesh.smoothing.filter_taubin(m, lamb=0.5, nu=0.5, iterations=100)

    op = "Laplacian x100, k=0.5"
    _row(ctx, op, "ours", ours("laplacian", k=0.5), extra=extra, note=note)
    _row(ctx, op, "trimesh", tri_lap, setup=tm, to_vf=tm_vf, extra=extra, note="volume_constraint off")
    _row(ctx, op, "Open3D", lambda m: m.filter_smooth_laplacian(100, 0.5), setup=lambda: _o3d_mesh(ctx.v, ctx.f),
         to_vf=_o3d_vf, extra=extra)
    op = "Taubin x100"
    _row(ctx, op, "ours", ours("taubin", k=0.5), extra=extra, note="k 0.5, mu default; 100 λ|μ pairs = 200 passes")
    _row(ctx, op, "ours x50", ours("taubin", k=0.5, iterations=50), extra=extra,
         note="50 λ|μ pairs = 100 passes, trimesh's count")
    _row(ctx, op, "trimesh", tri_taubin, setup=tm, to_vf=tm_vf, extra=extra, note="lamb 0.5, nu 0.5")
    _row(ctx, op, "Open3D", lambda m: m.filter_smooth_taubin(100), setup=lambda: _o3d_mesh(ctx.v, ctx.f),
         to_vf=_o3d_vf, extra=extra, note="defaults")
    op = "cotangent / curvature-weighted x100"
    _row(ctx, op, "ours cotangent", ours("cotan", k=0.5), extra=extra)
    _row(ctx, op, "ours curvature-weighted", ours("curvature", k=0.5), extra=extra, note="should keep creases")


def _remesh_extra(length: float):
    def extra(vf):
        from splatview.algorithms.mesh.common import edge_table

        v, f = _clean(*vf)
        e = edge_table(f, len(v)).edges
        mean_edge = float(np.linalg.norm(v[e[:, 0]] - v[e[:, 1]], axis=1).mean())
        p = v[f]
        ang = []
        for c in range(3):
            a = p[:, (c + 1) % 3] - p[:, c]
            b = p[:, (c + 2) % 3] - p[:, c]
            cos = np.einsum("ij,ij->i", a, b) / np.maximum(np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1),
                                                           1e-300)
            ang.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
        min_angle = np.min(ang, axis=0)
        return f"edge {mean_edge / length:.2f} L, {np.mean(min_angle >= 30):.1%} min angle >= 30°"
    return extra


def sec_remesh(ctx: Ctx) -> None:
    length = 0.01 * ctx.diag
    op = "remesh L=1% diag, 10 iterations"
    extra = _remesh_extra(length)

    def ours(_):
        return _ours("remesh", "remesh_arrays")(ctx.v, ctx.f, edge_length=length, iterations=10)[:2]

    _row(ctx, op, "ours", ours, extra=extra)

    def pml(ms):
        ms.meshing_isotropic_explicit_remeshing(iterations=10, targetlen=_pml().PureValue(length))
        return ms

    _row(ctx, op, "pymeshlab", pml, setup=lambda: _pml_set(ctx.v, ctx.f), to_vf=_pml_vf, extra=extra,
         note="isotropic explicit remeshing, defaults otherwise")


# ----------------------------------------------------------------------------- driving


def _warm_up() -> None:
    """Each of our operations once on a small sphere, untimed, so numba compiles or loads its cache."""
    from splatview.assets.surfaces import sphere_mesh

    s = sphere_mesh(3)
    v, f = np.asarray(s.points, np.float64), np.asarray(s.faces, np.int64)
    calls = [("qem", "qem_arrays", lambda fn: fn(v, f, target=0.1)),
             ("cluster", "cluster_arrays", lambda fn: [fn(v, f, placement=p) for p in ("mean", "quadric")]),
             ("cluster", "floating_cluster_arrays", lambda fn: fn(v, f, radius=0.1)),
             ("decimate", "decimate_arrays", lambda fn: fn(v, f, target=0.1)),
             ("envelope", "envelope_arrays", lambda fn: fn(v, f, 0.02, target=0.1)),
             ("progressive", "progressive_mesh", lambda fn: fn((v, f)).cursor().move_to(100)),
             ("subdivide", "loop_arrays", lambda fn: fn(v, f, levels=1)),
             ("smoothing", "smooth_arrays", lambda fn: [fn(v, f, method=m, iterations=2)
                                                        for m in ("laplacian", "taubin", "cotan", "curvature")]),
             ("remesh", "remesh_arrays", lambda fn: fn(v, f, edge_length=0.1, iterations=2))]
    for module, name, call in calls:
        try:
            call(_ours(module, name))
        except Exception:  # noqa: BLE001 - a failure shows again in its row
            pass


def _load(name: str, quick: bool) -> Ctx | None:
    from splatview.algorithms import io

    path = DATA / MESHES[name]
    if not path.exists():
        print(f"skipped {name}: {path.name} is not in the shared data folder", file=sys.stderr)
        return None
    m = io.read(path)
    v, f = _clean(m.points, m.faces)
    return Ctx(name, v, f, quick)


def rows(quick: bool = False, only=SECTIONS, meshes=tuple(MESHES)) -> list[dict]:
    """Every row of the table.

    Parameters
    ----------
    quick : bool
        One timed run instead of the best of 5, 20k distance samples instead of 100k, Open3D's Loop and the bunny's
        envelopes left out.
    only : sequence of str
        Sections of :data:`SECTIONS`.
    meshes : sequence of str
        Keys of :data:`MESHES`.

    Returns
    -------
    list of dict
    """
    _warm_up()
    out = []
    for name in meshes:
        ctx = _load(name, quick)
        if ctx is None:
            out.append({"mesh": name, "op": "—", "tool": "—", "err": f"skipped: {MESHES[name]} not found"})
            continue
        for sec in only:
            globals()[f"sec_{sec}"](ctx)
        out += ctx.rows
    return out


def _ratio(rows_: list[dict], r: dict) -> str:
    if not r.get("tool", "").startswith("ours") or r.get("s") is None:
        return ""
    anchors = [x["s"] for x in rows_ if x["mesh"] == r["mesh"] and x["op"] == r["op"]
               and not x["tool"].startswith("ours") and x.get("s")]
    return f"{r['s'] / min(anchors):.2f}" if anchors else ""


def table(rows_: list[dict]) -> str:
    """Markdown table of the rows.

    Parameters
    ----------
    rows_ : list of dict
        Keys ``mesh``, ``op``, ``tool``, ``s``, ``faces``, ``chamfer``, ``hausdorff``, ``topo``, ``extra``,
        ``note``, ``err`` (the row's reason when it could not run), ``qerr`` (when its quality could not be
        measured).

    Returns
    -------
    str
    """
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows_:
        if "err" in r:
            cells = [r["mesh"], r["op"], r["tool"], r["err"]] + [""] * (len(COLUMNS) - 5) + [r.get("note", "")]
        else:
            q = r.get("qerr")
            cells = [r["mesh"], r["op"], r["tool"], _fmt_time(r.get("s")), _ratio(rows_, r),
                     str(r.get("faces", "")), f"{r['chamfer']:.2e}" if "chamfer" in r else (q or ""),
                     f"{r['hausdorff']:.2e}" if "hausdorff" in r else "", r.get("topo", ""), r.get("extra", ""),
                     r.get("note", "")]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)


def _limit_memory(gib: float) -> None:
    """Cap the address space so that a runaway call fails its row (MemoryError) instead of the run."""
    try:
        import resource
        cap = int(gib * 2**30)
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        if hard != resource.RLIM_INFINITY:
            cap = min(cap, hard)
        resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    except (ImportError, ValueError, OSError):          # not on this platform
        pass


def _default_memory() -> float:
    try:
        return 0.6 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    except (ValueError, OSError, AttributeError):
        return 64.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="one timed run, 20k distance samples, no Open3D Loop, envelopes on fandisk only")
    ap.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections: " + ", ".join(SECTIONS))
    ap.add_argument("--mesh", default=",".join(MESHES), help="comma-separated meshes: " + ", ".join(MESHES))
    ap.add_argument("--markdown", help="also write the table to this file")
    ap.add_argument("--max-memory", type=float, default=_default_memory(),
                    help="address-space cap in GiB (default 60%% of RAM); a call beyond it fails its row")
    args = ap.parse_args(argv)
    _limit_memory(args.max_memory)
    only = [s.strip() for s in args.only.split(",") if s.strip()]
    meshes = [s.strip() for s in args.mesh.split(",") if s.strip()]
    for s in only:
        if s not in SECTIONS:
            ap.error(f"unknown section {s!r} (known: {', '.join(SECTIONS)})")
    for s in meshes:
        if s not in MESHES:
            ap.error(f"unknown mesh {s!r} (known: {', '.join(MESHES)})")
    if not DATA.is_dir():
        print(f"skipped: the shared data folder {DATA.name} is absent", file=sys.stderr)
        return 0
    rs = rows(quick=args.quick, only=only, meshes=meshes)
    head = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
            f"{platform.python_version()}; times: best of {1 if args.quick else 5} after an untimed call "
            f"(numba compiled); Chamfer/Hausdorff to the input as fractions of its bounding-box diagonal "
            f"({'20k' if args.quick else '100k'} samples); open/nm-e/nm-v = boundary edges / non-manifold "
            f"edges / non-manifold vertices")
    out = head + "\n\n" + table(rs)
    print(out)
    if args.markdown:
        Path(args.markdown).write_text(out + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
