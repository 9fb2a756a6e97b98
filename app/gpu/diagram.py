"""Headless diagram labels: the diagram pass's fragment program rendered into an integer (R32I) target,
one fragment per grid point, so the GPU labels can be compared with the CPU's
(:func:`splatview.algorithms.triangulate.metric.metric_labels`)."""
from __future__ import annotations

import moderngl
import numpy as np

from splatview.algorithms.core.datasets import DatasetError

from ..render_geometry import MAX_DIAGRAM_SITES, DiagramSites
from ..scene import DIAGRAM_METRICS
from .passes import UNIT_SITES, DiagramPass, sites_texture

__all__ = ["render_diagram_labels"]

MAX_LABEL_DIMS = 8192


def render_diagram_labels(sites, weights, metric: str, bounds, dims, renderer=None) -> np.ndarray:
    """The winning site of every grid point, computed by the diagram pass's fragment program on the GPU.

    Grid point (i, j) lies at (x0 + i (x1 - x0) / (nx - 1), y0 + j (y1 - y0) / (ny - 1)) as in
    ``metric_labels``; the GPU works in float32 relative to (x0, y0), so labels may differ from the float64
    CPU ones where the best two distances are within float32 rounding.

    Parameters
    ----------
    sites : array_like, shape (N, 2)
        1 <= N <= :data:`~splatview.app.render_geometry.MAX_DIAGRAM_SITES` finite sites.
    weights : array_like, shape (N,) or None
        Site weights (the weighted metrics need them; multiplicative ones > 0).
    metric : {"euclidean", "manhattan", "additive", "multiplicative"}
    bounds : sequence of 4 float
        (x0, y0, x1, y1), x0 < x1, y0 < y1.
    dims : sequence of 2 int
        (nx, ny), each in [2, 8192].
    renderer : Renderer, optional
        Whose context and program cache to use; default the process-wide headless renderer.

    Returns
    -------
    ndarray, shape (nx, ny) int32
        ``labels[i, j]``: the site index of least distance at grid point (i, j), ties to the lower index.

    Raises
    ------
    DatasetError
        Bad sites, weights, metric, bounds or dims, or too many sites.
    """
    s = np.asarray(sites, np.float64)
    if s.ndim != 2 or s.shape[1] != 2 or not 1 <= len(s) <= MAX_DIAGRAM_SITES or not np.isfinite(s).all():
        raise DatasetError(f"render_diagram_labels: expected 1 to {MAX_DIAGRAM_SITES} finite (N, 2) sites, "
                           f"got {s.shape}")
    if metric not in DIAGRAM_METRICS:
        raise DatasetError(f"render_diagram_labels: metric must be one of {', '.join(DIAGRAM_METRICS)}, got {metric!r}")
    w = None
    if metric in ("additive", "multiplicative"):
        if weights is None:
            raise DatasetError(f"render_diagram_labels: the {metric} metric needs weights")
        w = np.asarray(weights, np.float64).reshape(-1)
        if w.shape != (len(s),) or not np.isfinite(w).all() or (metric == "multiplicative" and (w <= 0).any()):
            raise DatasetError(f"render_diagram_labels: expected {len(s)} finite weights (> 0 for multiplicative)")
    b = np.asarray(bounds, np.float64).reshape(-1)
    if b.shape != (4,) or not np.isfinite(b).all() or not (b[0] < b[2] and b[1] < b[3]):
        raise DatasetError(f"render_diagram_labels: bounds must be x0 < x1, y0 < y1, got {bounds!r}")
    nx, ny = (int(d) for d in dims)
    if not (2 <= nx <= MAX_LABEL_DIMS and 2 <= ny <= MAX_LABEL_DIMS):
        raise DatasetError(f"render_diagram_labels: dims must be in [2, {MAX_LABEL_DIMS}], got {dims!r}")
    if renderer is None:
        from ..api import headless_renderer  # the app's process-wide renderer (api builds on gpu)
        renderer = headless_renderer()
    origin = b[:2]
    d = DiagramSites((s - origin).astype(np.float32), None if w is None else w.astype(np.float32), origin,
                     b[2:] - origin, 0.0, metric)
    t, ctx = renderer.t, renderer.ctx
    prog = renderer.program(DiagramPass.programs["labels"], {"LABELS": 1})
    tex = sites_texture(t, d)
    out = t.texture((nx, ny), 1, dtype="i4")
    fbo = t.framebuffer(color_attachments=[out])
    vao = t.vertex_array(prog.gl, [(renderer.quad, "2f", "a_corner")])
    try:
        fbo.use()
        ctx.viewport = (0, 0, nx, ny)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND)
        tex.use(location=UNIT_SITES)
        prog.update(DiagramPass.uniforms(d))
        prog.update({"u_dims": (float(nx), float(ny)), "u_edge_px": 0.0, "u_site_px": 0.0})
        vao.render(moderngl.TRIANGLE_STRIP, vertices=4)
        labels = np.frombuffer(fbo.read(components=1, dtype="i4", alignment=1), np.int32).reshape(ny, nx)
    finally:
        for o in (vao, fbo, out, tex):
            t.release(o)
    return np.ascontiguousarray(labels.T)
