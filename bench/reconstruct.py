"""Benchmark: surface reconstruction from point clouds, ours next to Open3D and pymeshlab in the same run,
on the same clouds — one table.

    .venv/bin/python bench/reconstruct.py [--quick] [--full] [--only clean,noisy,1m] [--markdown OUT.md]

The Stanford bunny (``stanford-bunny.obj`` of the shared data folder; the script says so and stops when it
is absent) is sampled area-uniformly to 100k points (``--quick``: 20k), once clean and once with Gaussian
noise along the normal of std 0.5% of the bounding-box diagonal. Rows:

* ``normals PCA k=20`` — ours ``pca_tangent_planes`` vs Open3D ``estimate_normals(KNN 20)`` vs pymeshlab
  ``compute_normal_for_point_clouds(k=20)``; quality: mean ``|n . n_true|`` against the exact face normals;
* ``MST orientation k=10`` — ours ``orient_normals_mst`` vs Open3D
  ``orient_normals_consistent_tangent_plane(10)``, both from our PCA normals; quality: the share of
  normals pointing the true way;
* surfaces — Hoppe, RBF, local Delaunay, patches, alpha shape, ball pivoting, Poisson depth 8 (ours), Open3D's
  alpha shape, ball pivoting and Poisson depth 8, pymeshlab's ball pivoting, screened Poisson depth 8 and
  alpha shape. Every tool gets the same input: the noisy or clean points with OUR normals (PCA k=20 + MST
  k=10), so the surface columns compare surface methods, not normal estimators; the same alpha and radii
  where the method has them. Quality: Chamfer and Hausdorff distances to the true mesh
  (:func:`splatview.algorithms.reconstruct.metrics.compare`, exact point-to-triangle, fractions of the
  bunny's bounding-box diagonal) and boundary / non-manifold edges / non-manifold vertices of the result.

``--full`` (or ``1m`` in ``--only``) adds Poisson depth 10 on 10^6 clean points. Our times exclude numba
compilation (each method is run once on a small cloud first). A method that is missing or fails prints
``n/a (reason)`` in its cell.
Open3D and pymeshlab are benchmark oracles here (the ``bench`` extra), never dependencies of splatview.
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
BUNNY = REPO.parent / "shared" / "data" / "stanford-bunny.obj"
COLUMNS = ("case", "ours s", "open3d s", "pymeshlab s", "ours chamfer", "o3d chamfer", "pml chamfer",
           "ours hausdorff", "o3d hausdorff", "pml hausdorff", "ours open/nm-e/nm-v", "o3d open/nm-e/nm-v",
           "pml open/nm-e/nm-v", "note")
TOOLS = ("ours", "o3d", "pml")
PML_ALPHA_MAX = 30_000     # pymeshlab's alpha shape (qhull with its checks) takes minutes beyond this


class NA(Exception):
    """A cell that could not be measured (the reason is printed)."""


def _reason(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return f"n/a ({text[:110]})"


def _timed(fn, *a, **k):
    t = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t


# ----------------------------------------------------------------------------- the tools


def _recon(name: str):
    return importlib.import_module(f"splatview.algorithms.reconstruct.{name}")


def ours_normals(p, k=20):
    from splatview.algorithms.points.normals import pca_tangent_planes
    return pca_tangent_planes(p, k=k)[1]


def ours_orient(p, n, k=10):
    from splatview.algorithms.points.normals import orient_normals_mst
    return orient_normals_mst(p, n, k=k)[0]


def ours_surface(method: str, p, n, params: dict):
    if method == "hoppe":
        return _recon("hoppe").hoppe_surface_arrays(p, n)
    if method == "rbf":
        return _recon("rbf").rbf_surface_arrays(p, n)
    if method == "local_delaunay":
        return p, _recon("local_delaunay").local_delaunay_arrays(p, n, k=20)
    if method == "patches":
        return p, _recon("patches").surface_patches_arrays(p).faces
    if method == "alpha":
        a = _recon("alpha").alpha_shape_arrays(p, params["alpha"])
        return a.points, a.faces
    if method == "ball_pivot":
        return p, _recon("ball_pivot").ball_pivot_arrays(p, n, params["radii"])
    if method.startswith("poisson"):
        r = _recon("poisson").poisson_arrays(p, n, depth=params["depth"])
        return r.vertices, r.faces
    raise NA(f"unknown method {method}")


def _o3d():
    try:
        import open3d as o3d
    except ImportError as exc:          # pragma: no cover - the bench extra is installed
        raise NA("open3d not installed") from exc
    return o3d


def _o3d_cloud(p, n=None):
    o3d = _o3d()
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(p, np.float64)))
    if n is not None:
        pcd.normals = o3d.utility.Vector3dVector(np.asarray(n, np.float64))
    return pcd


def o3d_normals(p, k=20):
    o3d = _o3d()
    pcd = _o3d_cloud(p)
    t = time.perf_counter()
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(k))
    return np.asarray(pcd.normals), time.perf_counter() - t


def o3d_orient(p, n, k=10):
    pcd = _o3d_cloud(p, n)
    t = time.perf_counter()
    pcd.orient_normals_consistent_tangent_plane(k)
    return np.asarray(pcd.normals), time.perf_counter() - t


def o3d_surface(method: str, p, n, params: dict):
    o3d = _o3d()
    pcd = _o3d_cloud(p, n)
    tm = o3d.geometry.TriangleMesh
    t = time.perf_counter()
    if method == "alpha":
        mesh = tm.create_from_point_cloud_alpha_shape(pcd, params["alpha"])
    elif method == "ball_pivot":
        mesh = tm.create_from_point_cloud_ball_pivoting(pcd, o3d.utility.DoubleVector(list(params["radii"])))
    elif method.startswith("poisson"):
        mesh, _ = tm.create_from_point_cloud_poisson(pcd, depth=params["depth"])
    else:
        raise NA("no such method")
    dt = time.perf_counter() - t
    return (np.asarray(mesh.vertices), np.asarray(mesh.triangles)), dt


def _pml():
    try:
        import pymeshlab
    except ImportError as exc:          # pragma: no cover
        raise NA("pymeshlab not installed") from exc
    return pymeshlab


def _pml_set(p, n=None):
    pml = _pml()
    ms = pml.MeshSet()
    if n is None:
        ms.add_mesh(pml.Mesh(vertex_matrix=np.asarray(p, np.float64)))
    else:
        ms.add_mesh(pml.Mesh(vertex_matrix=np.asarray(p, np.float64), v_normals_matrix=np.asarray(n, np.float64)))
    return pml, ms


def pml_normals(p, k=20):
    _, ms = _pml_set(p)
    t = time.perf_counter()
    ms.compute_normal_for_point_clouds(k=k)
    return ms.current_mesh().vertex_normal_matrix(), time.perf_counter() - t


def pml_surface(method: str, p, n, params: dict):
    pml, ms = _pml_set(p, n)
    t = time.perf_counter()
    if method == "ball_pivot":
        ms.generate_surface_reconstruction_ball_pivoting(ballradius=pml.PureValue(float(params["radii"][0])))
    elif method.startswith("poisson"):
        ms.generate_surface_reconstruction_screened_poisson(depth=params["depth"], preclean=False,
                                                           threads=os.cpu_count() or 1)
    elif method == "alpha":
        if len(p) > PML_ALPHA_MAX:
            raise NA(f"skipped above {PML_ALPHA_MAX // 1000}k points: MeshLab's qhull runs consistency checks, "
                     "over 10 min at 100k")
        ms.generate_alpha_shape(alpha=pml.PureValue(float(params["alpha"])), filtering="Alpha Shape")
    else:
        raise NA("no such method")
    dt = time.perf_counter() - t
    m = ms.current_mesh()
    return (m.vertex_matrix(), m.face_matrix()), dt


# ----------------------------------------------------------------------------- measuring


def _quality(vf, truth, samples: int) -> dict:
    from splatview.algorithms.reconstruct.metrics import compare, mesh_metrics

    v, f = np.asarray(vf[0], np.float64), np.asarray(vf[1], np.int64).reshape(-1, 3)
    if len(f) == 0:
        raise NA("no triangles")
    used = np.unique(f)                      # the tools' meshes may keep unused input points
    remap = np.full(len(v), -1, np.int64)
    remap[used] = np.arange(len(used))
    v, f = v[used], remap[f]
    c = compare((v, f), truth, samples=samples, seed=1)
    m = mesh_metrics((v, f))
    return {"chamfer": c["chamfer"], "hausdorff": c["hausdorff"],
            "edges": f"{m['boundary_edges']}/{m['nonmanifold_edges']}/{m['nonmanifold_vertices']}"}


def _sci(x) -> str:
    return f"{x:.2e}"


def _fmt_time(t) -> str:
    if t is None:
        return "—"
    return f"{t:.3f}" if t < 10 else f"{t:.1f}"


def _surface_row(case, method, p, n, params, truth, samples, o3d_ok, pml_ok, note) -> dict:
    row = {"case": case, "note": note}
    runners = {"ours": lambda: _timed(ours_surface, method, p, n, params)}
    if o3d_ok:
        runners["o3d"] = lambda: o3d_surface(method, p, n, params)
    if pml_ok:
        runners["pml"] = lambda: pml_surface(method, p, n, params)
    for tool, run in runners.items():
        try:
            vf, dt = run()
            row[f"{tool}_s"] = dt
        except Exception as exc:  # noqa: BLE001 - any failure only blanks its cell
            row[f"{tool}_err"] = _reason(exc)
            continue
        try:
            q = _quality(vf, truth, samples)
            row.update({f"{tool}_{k}": v for k, v in q.items()})
        except Exception as exc:  # noqa: BLE001 - any failure only blanks its cell
            row[f"{tool}_qerr"] = _reason(exc)
    return row


def _normal_rows(tag, p, n_true) -> tuple[list[dict], np.ndarray | None]:
    rows = []
    r = {"case": f"{tag}: normals PCA k=20", "note": "quality: mean |n·n_true| (exact face normals)"}
    ours = None
    for tool, fn in (("ours", lambda: _timed(ours_normals, p, 20)), ("o3d", lambda: o3d_normals(p, 20)),
                     ("pml", lambda: pml_normals(p, 20))):
        try:
            nrm, dt = fn()
            nrm = np.asarray(nrm, np.float64)
            r[f"{tool}_s"] = dt
            r[f"{tool}_chamfer"] = f"{np.abs(np.einsum('ij,ij->i', nrm, n_true)).mean():.4f}"
            if tool == "ours":
                ours = nrm
        except Exception as exc:  # noqa: BLE001 - any failure only blanks its cell
            r[f"{tool}_err"] = _reason(exc)
    rows.append(r)
    r = {"case": f"{tag}: MST orientation k=10", "note": "both from our PCA normals; quality: share pointing "
                                                          "the true way"}
    oriented = None
    if ours is None:
        r["ours_err"] = r["o3d_err"] = "n/a (no PCA normals)"
    else:
        for tool, fn in (("ours", lambda: _timed(ours_orient, p, ours, 10)), ("o3d", lambda: o3d_orient(p, ours, 10))):
            try:
                nrm, dt = fn()
                nrm = np.asarray(nrm, np.float64)
                r[f"{tool}_s"] = dt
                agree = float((np.einsum("ij,ij->i", nrm, n_true) > 0).mean())
                r[f"{tool}_chamfer"] = f"{agree:.4f}"
                if tool == "ours":
                    oriented = nrm
            except Exception as exc:  # noqa: BLE001 - any failure only blanks its cell
                r[f"{tool}_err"] = _reason(exc)
    r["pml_err"] = "—"
    rows.append(r)
    return rows, oriented


SURFACES = [("Hoppe", "hoppe", False, False), ("RBF", "rbf", False, False),
            ("local Delaunay k=20", "local_delaunay", False, False), ("patches", "patches", False, False),
            ("alpha shape", "alpha", True, True), ("ball pivoting", "ball_pivot", True, True),
            ("Poisson depth 8", "poisson8", True, True)]


def _warm_up(truth_mesh) -> None:
    """Run each of our methods once on a small cloud so numba compiles (or loads its cache) untimed."""
    from splatview.algorithms.points.sampling import sample_surface

    c = sample_surface(truth_mesh, 3000, seed=9)
    p = np.asarray(c.points, np.float64)
    n = np.asarray(c.normals, np.float64)
    try:
        ours_orient(p, ours_normals(p))
    except Exception:  # noqa: BLE001 - any failure only blanks its cell
        pass
    params = _params(p, 8)
    for _, method, _, _ in SURFACES:
        try:
            ours_surface(method, p, n, params)
        except Exception:  # noqa: BLE001 - any failure only blanks its cell
            pass
    _quality((truth_mesh.points, truth_mesh.faces), truth_mesh, 1000)


def _params(p, depth) -> dict:
    out = {"depth": depth}
    try:
        out["alpha"] = float(_recon("alpha").suggest_alpha(p))
    except Exception as exc:  # noqa: BLE001 - any failure only blanks its cell
        out["alpha"] = None
        out["alpha_err"] = _reason(exc)
    try:
        out["radii"] = tuple(float(r) for r in _recon("ball_pivot").suggest_radii(p))
    except Exception as exc:  # noqa: BLE001 - any failure only blanks its cell
        out["radii"] = None
        out["radii_err"] = _reason(exc)
    return out


def rows(quick: bool = False, full: bool = False, only=("clean", "noisy")) -> list[dict]:
    """Every row of the table.

    Parameters
    ----------
    quick : bool
        20k points instead of 100k (and 20k distance samples).
    full : bool
        Add Poisson depth 10 on 10^6 clean points.
    only : sequence of str
        Which clouds: ``clean``, ``noisy``, ``1m`` (the same as ``full``).

    Returns
    -------
    list of dict
    """
    from splatview.algorithms import io
    from splatview.algorithms.points.sampling import sample_surface

    truth = io.read(BUNNY)
    n_pts = 20_000 if quick else 100_000
    samples = 20_000 if quick else 100_000
    _warm_up(truth)
    out = []
    for tag, noise in (("clean", 0.0), ("noisy", 0.005)):
        if tag not in only:
            continue
        name = f"{tag} {n_pts // 1000}k"
        cloud = sample_surface(truth, n_pts, seed=0, noise=noise)
        p = np.asarray(cloud.points, np.float64)
        n_true = np.asarray(cloud.normals, np.float64)
        print(f"  {name}: normals ...", file=sys.stderr, flush=True)
        nrows, n = _normal_rows(name, p, n_true)
        out += nrows
        if n is None:
            n = n_true
            normals_note = "true normals (ours failed)"
        else:
            normals_note = "all tools: our PCA+MST normals"
        params = _params(p, 8)
        for label, method, o3d_ok, pml_ok in SURFACES:
            print(f"  {name}: {label} ...", file=sys.stderr, flush=True)
            note = normals_note if method not in ("alpha", "patches") else "no normals used"
            if method == "alpha":
                if params["alpha"] is None:
                    out.append({"case": f"{name}: {label}", "ours_err": params["alpha_err"]})
                    continue
                note += f"; alpha {params['alpha']:.4g} for all"
            if method == "ball_pivot":
                if params["radii"] is None:
                    out.append({"case": f"{name}: {label}", "ours_err": params["radii_err"]})
                    continue
                note += f"; radii {', '.join(f'{r:.3g}' for r in params['radii'])} (pymeshlab: the first)"
            out.append(_surface_row(f"{name}: {label}", method, p, n, params, truth, samples, o3d_ok, pml_ok,
                                    note))
    if full or "1m" in only:
        print("  clean 1M: Poisson depth 10 ...", file=sys.stderr, flush=True)
        cloud = sample_surface(truth, 1_000_000, seed=0)
        p = np.asarray(cloud.points, np.float64)
        try:
            n = ours_orient(p, ours_normals(p))
            note = "all tools: our PCA+MST normals"
        except Exception as exc:  # noqa: BLE001 - any failure only blanks its cell
            n, note = np.asarray(cloud.normals, np.float64), f"true normals ({_reason(exc)})"
        out.append(_surface_row("clean 1M: Poisson depth 10", "poisson10", p, n, {"depth": 10}, truth, samples,
                                True, True, note))
    return out


def table(rows_: list[dict]) -> str:
    """Markdown table of the rows.

    Parameters
    ----------
    rows_ : list of dict
        Keys ``case``, ``<tool>_s``, ``<tool>_chamfer``, ``<tool>_hausdorff``, ``<tool>_edges``,
        ``<tool>_err``, ``<tool>_qerr``, ``note`` for tool in ours, o3d, pml.

    Returns
    -------
    str
    """
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows_:
        def cell(tool, key):
            if f"{tool}_err" in r:
                return r[f"{tool}_err"] if key == "s" else ""
            if key == "s":
                return _fmt_time(r.get(f"{tool}_s"))
            if f"{tool}_qerr" in r:
                return r[f"{tool}_qerr"] if key == "chamfer" else ""
            v = r.get(f"{tool}_{key}")
            if v is None:
                return "—"
            return _sci(v) if isinstance(v, float) else str(v)
        cells = [r["case"]] + [cell(t, "s") for t in TOOLS] + [cell(t, "chamfer") for t in TOOLS] \
            + [cell(t, "hausdorff") for t in TOOLS] + [cell(t, "edges") for t in TOOLS] + [r.get("note", "")]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="20k points instead of 100k")
    ap.add_argument("--full", action="store_true", help="add Poisson depth 10 on 10^6 points")
    ap.add_argument("--only", default="clean,noisy", help="comma-separated clouds: clean, noisy, 1m")
    ap.add_argument("--markdown", help="also write the table to this file")
    args = ap.parse_args(argv)
    if not BUNNY.exists():
        print(f"skipped: the bunny mesh {BUNNY.name} is not in the shared data folder", file=sys.stderr)
        return 0
    only = tuple(s.strip() for s in args.only.split(","))
    rs = rows(quick=args.quick, full=args.full, only=only)
    head = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
            f"{platform.python_version()}; bunny sampled to {'20k' if args.quick else '100k'} points; "
            f"Chamfer/Hausdorff as fractions of the bounding-box diagonal; open/nm-e/nm-v = boundary edges / "
            f"non-manifold edges / non-manifold vertices; normal rows: the quality in the chamfer columns")
    out = head + "\n\n" + table(rs)
    print(out)
    if args.markdown:
        Path(args.markdown).write_text(out + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
