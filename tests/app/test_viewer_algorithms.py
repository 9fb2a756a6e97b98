"""The Cutting and Selection panels under Xvfb (``--test-script algorithms``): each button runs its
algorithm as a job on the opened volume and adds the expected layers; the plane widget follows a right
drag. Expected results are computed here with the library API on the same data and parameters."""
from __future__ import annotations

import json
import os
import shutil
import subprocess

import numpy as np
import pytest
from test_viewer import _viewer_cmd

pytestmark = pytest.mark.skipif(shutil.which("xvfb-run") is None and not os.environ.get("DISPLAY"),
                                reason="needs xvfb-run (apt install xvfb) or a DISPLAY to open the viewer window")


def two_blobs():
    from splatview.algorithms.core.datasets import ImageData
    n = 32
    im = ImageData((n, n, n), origin=(-1, -1, -1), spacing=(2 / (n - 1),) * 3)
    x, y, z = np.meshgrid(*[im.axis_coords(a) for a in range(3)], indexing="ij")
    f = np.exp(-((x - 0.45) ** 2 + y ** 2 + z ** 2) / 0.08) + np.exp(-((x + 0.45) ** 2 + y ** 2 + z ** 2) / 0.08)
    return im.replace(point_data={"density": f.astype(np.float32)})


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from splatview.algorithms import io
    tmp = tmp_path_factory.mktemp("viewer_alg")
    src = io.write(tmp / "blobs.vti", two_blobs())
    log, shot = tmp / "log.json", tmp / "shot.png"
    env = dict(os.environ, SPLATVIEW_NO_INI="1")
    proc = subprocess.run(_viewer_cmd(["--size", "1024x700", "--test-script", "algorithms", "--test-file", str(src),
                                       "--test-log", str(log), "--screenshot", str(shot)]),
                          cwd=tmp, env=env, capture_output=True, text=True, timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    doc = json.loads(log.read_text())
    assert doc.get("finished") and "exception" not in doc, doc.get("exception")
    assert not doc.get("failed_clicks"), doc.get("failed_clicks")
    assert doc["errors"] == [], doc["errors"]
    return doc["algorithms"]


def test_cutting_panel_results_match_the_api(run):
    from splatview.algorithms.extract.contour import isosurface
    from splatview.algorithms.extract.cutting import cut, extract_brick
    from splatview.algorithms.extract.implicit import Plane
    vol = two_blobs()
    (plane,) = run["plane_cut"]
    want = cut(vol, Plane(0, 0, 1, 0))
    assert plane["type"] == "TriangleMesh" and plane["points"] == want.n_points and plane["cells"] == want.n_cells
    (iso,) = run["iso"]
    want = isosurface(vol, "density", 0.5)
    assert iso["type"] == "TriangleMesh" and iso["cells"] == want.n_cells > 100
    brick, extent = run["brick"]
    want = extract_brick(vol, (8, 24), (8, 24), (8, 24))            # the panel's default: d//4 .. 3d//4
    assert brick["type"] == "ImageData" and brick["points"] == want.n_points == 17 ** 3
    assert brick["volume_style"] == "surface"                        # drawn as the color-mapped brick
    assert extent["type"] == "UnstructuredGrid" and extent["cells"] == 12
    assert [s["points"] for s in run["slices"]] == [32 * 32] * 3
    assert run["widget_enabled"] is True
    assert run["widget_moved_along_normal"] > 1e-3 and np.isclose(run["widget_moved"], run["widget_moved_along_normal"])


def test_path_field_opens_and_saves(run):
    """The volume was opened through the Scene panel's typed-path field, and saved back through it."""
    from splatview.algorithms import io
    assert run["saved"] is not None
    back = io.read(run["saved"])
    assert back.dims == (32, 32, 32) and np.allclose(back.point_data["density"], two_blobs().point_data["density"])


def test_selection_panel_results_match_the_api(run):
    from splatview.algorithms.extract.selection import connected_components, select_cells, select_points
    vol = two_blobs()
    (cells,) = run["cells"]
    want = select_cells(vol, "density", 0.5, 10.0, "all")
    assert cells["type"] == "UnstructuredGrid" and cells["cells"] == want.n_cells > 0
    (pts,) = run["points"]
    want_points = select_points(vol, "density", "range", lo=0.5, hi=10.0)
    assert pts["type"] == "PointCloud" and pts["points"] == want_points.n_points
    (comp,) = run["components"]
    labelled = connected_components(want, "vertex", "all")
    assert comp["cells"] == labelled.n_cells
    assert len(np.unique(labelled.cell_data["component"])) == 2     # the two blobs
