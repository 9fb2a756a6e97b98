"""Bricks (VOI) are views of the source's arrays: memory shared with the source, values equal to fancy
indexing of the source, read-only like every dataset array; copy=True shares nothing."""
import numpy as np
import pytest

from splatview.algorithms.core.datasets import ImageData, RectilinearGrid, StructuredGrid
from splatview.algorithms.extract.cutting import brick_indices, extract_brick


def _sources():
    rng = np.random.default_rng(0)
    dims = (21, 17, 13)
    f = np.asfortranarray(rng.random(dims, dtype=np.float32))
    v = rng.random(dims + (3,))
    c = rng.random((20, 16, 12)).astype(np.float32)
    t = rng.random(dims + (4,))
    axes = [np.cumsum(rng.uniform(0.5, 1.5, d)) for d in dims]
    gp = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1) + rng.uniform(-0.1, 0.1, dims + (3,))
    return [ImageData(dims, (1, 2, 3), (0.5, 1, 2), point_data={"f": f, "v": v}, cell_data={"c": c}),
            ImageData(dims, point_data={"t": t}, times=[0, 1, 2, 3]),
            RectilinearGrid(*axes, point_data={"f": f}, cell_data={"c": c}),
            StructuredGrid(gp, point_data={"v": v}, cell_data={"c": c})]


@pytest.mark.parametrize("ext,stride", [(((2, 18), (0, 16), (3, 9)), 1), (((1, 20), (2, 13), (0, 12)), (3, 2, 5)),
                                        (((4, 4), None, (5, 11)), 2), ((None, None, None), 1)])
def test_brick_arrays_are_views_with_the_source_values(ext, stride):
    for src in _sources():
        b = extract_brick(src, *ext, stride=stride)
        pidx, cidx = brick_indices(src.dims, *ext, stride=stride)
        for nm, a in src.point_data.items():
            out = b.point_data[nm]
            assert np.shares_memory(out, a), (type(src).__name__, nm)
            assert not out.flags.writeable
            assert np.array_equal(out, a[np.ix_(*pidx)])
        for nm, a in src.cell_data.items():
            assert np.shares_memory(b.cell_data[nm], a)
            assert np.array_equal(b.cell_data[nm], a[np.ix_(*cidx)])
        if isinstance(src, RectilinearGrid):
            assert all(np.shares_memory(b.coords[ax], src.coords[ax]) for ax in range(3))
        if isinstance(src, StructuredGrid):
            assert np.shares_memory(b.grid_points, src.grid_points)
            assert np.array_equal(b.grid_points, src.grid_points[np.ix_(*pidx)])
        # the brick's points are the source's points at the kept indices
        want = src.points.reshape(src.dims + (3,), order="F")[np.ix_(*pidx)].reshape(-1, 3, order="F")
        assert np.allclose(b.points, want)


def test_brick_copy_shares_nothing():
    for src in _sources():
        b = extract_brick(src, (2, 15), (1, 9), (0, 8), stride=(2, 1, 3), copy=True)
        v = extract_brick(src, (2, 15), (1, 9), (0, 8), stride=(2, 1, 3))
        for nm, a in src.point_data.items():
            assert not np.shares_memory(b.point_data[nm], a)
            assert np.array_equal(b.point_data[nm], v.point_data[nm])
        for nm, a in src.cell_data.items():
            assert not np.shares_memory(b.cell_data[nm], a)
        if isinstance(src, StructuredGrid):
            assert not np.shares_memory(b.grid_points, src.grid_points)


def test_a_large_brick_costs_no_copy():
    n = 160
    f = np.asfortranarray(np.random.default_rng(1).random((n, n, n), dtype=np.float32))
    img = ImageData((n, n, n), point_data={"f": f})
    b = extract_brick(img, (20, 129), (20, 129), (20, 129))
    assert b.dims == (110, 110, 110)
    assert np.shares_memory(b.point_data["f"], f)
