"""Negative numbers on the command line: every option that takes numbers accepts a value starting with a
minus sign, written as the next argument or after ``=``, in every command (argparse alone reads
``-60,25,2.6`` as an unknown option and answers "expected one argument")."""
from __future__ import annotations

import argparse

import numpy as np
import pytest

from splatview.app import cli

# (command words, option, value, what the command receives); None: the option's own range error
CASES = [
    (["render", "a.ply"], "--camera", "-60,25,2.6", (-60.0, 25.0, 2.6)),
    (["render", "a.ply"], "--fov", "-10", -10.0),
    (["render", "a.ply"], "--radius-scale", "-1.5", -1.5),
    (["render", "a.ply"], "--px-clamp", "-1,4", (-1.0, 4.0)),
    (["render", "a.ply"], "--splat-k", "-3", -3),
    (["render", "a.ply"], "--cutoff", "-2e0", -2.0),
    (["render", "a.ply"], "--eps", "-.5", -0.5),
    (["render", "a.ply"], "--color", "-1,0,0", None),
    (["render", "a.ply"], "--background", "-0.5,0,0", None),
    (["render", "a.ply"], "--range", "-5,-1", (-5.0, -1.0)),
    (["render", "a.ply"], "--point-size", "-2", -2.0),
    (["render", "a.ply"], "--time", "-1", -1),
    (["render", "a.ply"], "--size", "-5x4", None),
    (["view"], "--size", "-5x4", None),
    (["view"], "--frames", "-1", -1),
    (["path", "orbit", "a.ply", "-o", "p.json", "--frames", "4"], "--elevation", "-30", -30.0),
    (["path", "orbit", "a.ply", "-o", "p.json", "--elevation", "5"], "--frames", "-3", -3),
    (["path", "orbit", "a.ply", "-o", "p.json", "--frames", "4"], "--distance", "-2.5", -2.5),
    (["path", "orbit", "a.ply", "-o", "p.json", "--frames", "4"], "--fps", "-30", -30.0),
    (["path", "orbit", "a.ply", "-o", "p.json", "--frames", "4"], "--fov", "-45", -45.0),
    (["path", "orbit", "a.ply", "-o", "p.json", "--frames", "4"], "--size", "-640x480", None),
    (["path", "convert", "in.json", "-o", "out.json"], "--fps", "-1e1", -10.0),
    (["path", "convert", "in.json", "-o", "out.json"], "--size", "-640x480", None),
    (["cut", "v.nhdr", "-o", "c.vti"], "--brick", "-1:5,0:3,-2:-1", ([(-1, 5), (0, 3), (-2, -1)], 1)),
    (["cut", "v.nhdr", "-o", "c.vti"], "--slice", "z=-1", {"z": -1}),
    (["cut", "v.nhdr", "-o", "c.ply"], "--plane", "-1,0,0,-5", (-1.0, 0.0, 0.0, -5.0)),
    (["cut", "v.nhdr", "-o", "c.ply"], "--sphere", "-1,-2,-3,4", (-1.0, -2.0, -3.0, 4.0)),
    (["cut", "v.nhdr", "-o", "c.ply"], "--cylinder", "-1,0,0,-0.5,1,0,2", (-1.0, 0.0, 0.0, -0.5, 1.0, 0.0, 2.0)),
    (["cut", "v.nhdr", "-o", "c.ply"], "--quadric", "-1,-1,-1,0,0,0,0,0,0,-4",
     (-1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -4.0)),
    (["cut", "v.nhdr", "-o", "c.ply"], "--box", "-1,-1,-1,1,1,1", (-1.0, -1.0, -1.0, 1.0, 1.0, 1.0)),
    (["cut", "v.nhdr", "-o", "c.ply"], "--iso", "-1e3", -1000.0),
    (["cut", "v.nhdr", "-o", "c.ply", "--iso", "3"], "--time", "-1", -1),
    (["select", "f.vti", "-o", "s.vtu"], "--min", "-5", -5.0),
    (["select", "f.vti", "-o", "s.vtu"], "--max", "-5.5", -5.5),
    (["select", "f.vti", "-o", "s.vtu"], "--range", "-5:-1", (-5.0, -1.0)),
    (["select", "f.vti", "-o", "s.ply"], "--approx", "-5", -5.0),
    (["select", "f.vti", "-o", "s.ply"], "--gradient", "-1", -1.0),
    (["select", "f.vti", "-o", "s.ply", "--approx", "1"], "--tol", "-0.5", -0.5),
    (["select", "f.vti", "-o", "s.vtu", "--min", "1"], "--components", "seed=-1,-2,-3", ("seed", (-1.0, -2.0, -3.0))),
    (["select", "f.vti", "-o", "s.vtu", "--min", "1"], "--time", "-1", -1),
    (["sample", "m.obj", "-o", "c.ply"], "-n", "-5", -5),
    (["sample", "m.obj", "-o", "c.ply", "-n", "5"], "--seed", "-1", -1),
    (["sample", "m.obj", "-o", "c.ply", "-n", "5"], "--noise", "-0.1", -0.1),
    (["sample", "m.obj", "-o", "c.ply", "-n", "5"], "--outliers", "-0.2", -0.2),
    (["triangulate", "p.ply", "-o", "t.ply"], "--dims", "-2", None),
    (["triangulate", "p.ply", "-o", "t.ply"], "--min-angle", "-5", -5.0),
    (["triangulate", "p.ply", "-o", "t.ply"], "--max-area", "-1", None),
    (["triangulate", "p.ply", "-o", "t.vtu"], "--bounds", "-2,-1,0,1", (-2.0, -1.0, 0.0, 1.0)),
    (["voronoi", "p.ply", "-o", "l.vti", "--dims", "4,4"], "--bounds", "-1,-2,1,-0.5", (-1.0, -2.0, 1.0, -0.5)),
    (["voronoi", "p.ply", "-o", "l.vti", "--bounds", "0,0,1,1"], "--dims", "-4,4", None),
    (["interpolate", "p.ply", "-o", "g.vti", "--scalar", "f", "--dims", "4,4"], "--bounds", "-3,-2,-1,0",
     (-3.0, -2.0, -1.0, 0.0)),
    (["interpolate", "p.ply", "-o", "g.vti", "--scalar", "f", "--bounds", "0,0,1,1"], "--dims", "-4,4", None),
    (["interpolate", "p.ply", "-o", "g.vti", "--scalar", "f", "--dims", "4,4"], "--epsilon", "-2", -2.0),
    (["interpolate", "p.ply", "-o", "g.vti", "--scalar", "f", "--dims", "4,4"], "--support", "-0.5", -0.5),
    (["interpolate", "p.ply", "-o", "g.vti", "--scalar", "f", "--dims", "4,4"], "--smoothing", "-1e-3", -0.001),
    (["metrics", "m.ply"], "--samples", "-5", None),
    (["metrics", "m.ply"], "--seed", "-1", -1),
    (["normals", "p.ply", "-o", "n.ply"], "--k", "-3", -3),
    (["normals", "p.ply", "-o", "n.ply"], "--radius", "-0.5", -0.5),
    (["normals", "p.ply", "-o", "n.ply", "--orient", "viewpoint"], "--viewpoint", "-1,-2,3", (-1.0, -2.0, 3.0)),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "patches"], "--k", "-4", -4),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "patches"], "--angle", "-30", -30.0),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "patches"], "--min-patch", "-2", -2),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "rbf"], "--support", "-0.2", -0.2),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "rbf"], "--offset", "-0.05", -0.05),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "rbf"], "--smoothing", "-1", -1.0),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "alpha"], "--alpha", "-0.1", -0.1),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "ball-pivot"], "--radii", "-0.1,0.2", (-0.1, 0.2)),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "poisson"], "--depth", "-8", -8),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "poisson"], "--screening", "-4", -4.0),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "poisson"], "--trim", "-.1", -0.1),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "hoppe"], "--cell", "-0.01", -0.01),
    (["reconstruct", "p.ply", "-o", "m.ply", "--method", "hoppe"], "--max-distance", "-1e-2", -0.01),
    (["simplify", "m.ply", "-o", "s.ply", "--method", "cluster"], "--target", "-0.5", -0.5),
    (["simplify", "m.ply", "-o", "s.ply", "--method", "cluster"], "--faces", "-10", -10),
    (["simplify", "m.ply", "-o", "s.ply", "--method", "cluster"], "--epsilon", "-1e-2", -0.01),
    (["simplify", "m.ply", "-o", "s.ply", "--method", "cluster"], "--feature-angle", "-30", -30.0),
    (["simplify", "m.ply", "-o", "s.ply", "--method", "cluster"], "--attribute-weight", "-1", -1.0),
    (["lod", "m.pmesh", "-o", "l.ply"], "--faces", "-5", -5),
    (["lod", "m.pmesh", "-o", "l.ply"], "--target", "-.5", -0.5),
    (["subdivide", "m.ply", "-o", "s.ply"], "--levels", "-1", -1),
    (["subdivide", "m.ply", "-o", "s.ply", "--adaptive", "h"], "--threshold", "-0.2", -0.2),
    (["smooth", "m.ply", "-o", "s.ply", "--method", "taubin"], "--iterations", "-10", -10),
    (["smooth", "m.ply", "-o", "s.ply", "--method", "taubin"], "--k", "-0.5", -0.5),
    (["smooth", "m.ply", "-o", "s.ply", "--method", "taubin"], "--mu", "-0.53", -0.53),
    (["remesh", "m.ply", "-o", "r.ply"], "--edge-length", "-0.1", -0.1),
    (["remesh", "m.ply", "-o", "r.ply"], "--iterations", "-3", -3),
    (["remesh", "m.ply", "-o", "r.ply"], "--feature-angle", "-45", -45.0),
    (["transform", "m.ply", "-o", "t.ply"], "--matrix", "1,0,0,-1,0,1,0,-2,0,0,1,-3,0,0,0,1",
     [(1.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, -2.0, 0.0, 0.0, 1.0, -3.0, 0.0, 0.0, 0.0, 1.0)]),
    (["transform", "m.ply", "-o", "t.ply"], "--translate", "-1,-2,3", [(-1.0, -2.0, 3.0)]),
    (["transform", "m.ply", "-o", "t.ply"], "--rotate", "-1,0,0,-90", [(-1.0, 0.0, 0.0, -90.0)]),
    (["transform", "m.ply", "-o", "t.ply"], "--scale", "-2", [(-2.0,)]),
    (["transform", "m.ply", "-o", "t.ply", "--warp", "h"], "--factor", "-0.5", -0.5),
    (["transform", "m.ply", "-o", "t.ply", "--scale", "2"], "--center", "-1,-2,-3", [(-1.0, -2.0, -3.0)]),
    (["skeleton", "m.ply", "-o", "s.ply"], "--min-angle", "-10", -10.0),
    (["skeleton", "m.ply", "-o", "s.ply"], "--simplify", "-0.1", -0.1),
]


def _dest(option: str) -> str:
    return {"-n": "n"}.get(option, option.lstrip("-").replace("-", "_"))


@pytest.fixture
def received(monkeypatch):
    """Replace every command's function with one that records the arguments it was given."""
    from splatview.app.commands import cut as cut_cmd
    from splatview.app.commands import (
        interpolate,
        lod,
        metrics,
        normals,
        path,
        reconstruct,
        remesh,
        render,
        sample,
        select,
        simplify,
        skeleton,
        smooth,
        subdivide,
        transform,
        triangulate,
        view,
        voronoi,
    )
    got = []

    def record(args):
        got.append(args)
        return 0
    for mod, names in ((render, ["run"]), (view, ["run"]), (cut_cmd, ["run"]), (select, ["run"]),
                       (sample, ["run"]), (path, ["run_orbit", "run_convert"]), (triangulate, ["run"]),
                       (voronoi, ["run"]), (interpolate, ["run"]), (normals, ["run"]), (reconstruct, ["run"]),
                       (metrics, ["run"]), (simplify, ["run"]), (lod, ["run"]), (subdivide, ["run"]),
                       (smooth, ["run"]), (remesh, ["run"]), (transform, ["run"]), (skeleton, ["run"])):
        for name in names:
            monkeypatch.setattr(mod, name, record)
    return got


def _plain(x):
    """Nested tuples/lists/dicts of numbers as lists/dicts of floats (strings kept), for exact comparison."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (tuple, list)):
        return [_plain(v) for v in x]
    return x if isinstance(x, str) else float(x)


@pytest.mark.parametrize("equals", [False, True], ids=["separate", "equals"])
@pytest.mark.parametrize("words, option, value, expected", CASES, ids=[f"{c[0][0]} {c[1]}" for c in CASES])
def test_negative_value_reaches_the_command(words, option, value, expected, equals, received, capsys):
    argv = words + ([f"{option}={value}"] if equals else [option, value])
    rc = cli.main(argv)
    err = capsys.readouterr().err
    assert "expected one argument" not in err and "unrecognized arguments" not in err, err
    if expected is None:               # the option's own check of the number (one line, exit 2)
        assert rc == 2 and option in err and value in err, err
        assert len(err.strip().splitlines()) == 1
        return
    assert rc == 0, err
    (args,) = received
    assert _plain(getattr(args, _dest(option))) == _plain(expected)


def _numeric_options(parser: argparse.ArgumentParser, words=()):
    """(command words, option) for every option of every (sub)command whose value is converted by a type
    function (numbers, number lists, sizes, colors, index extents)."""
    from splatview.app.commands._common import on_off
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _numeric_options(sub, (*words, name))
        elif action.option_strings and action.type not in (None, str, on_off):
            yield words, action.option_strings[0]


def test_every_numeric_option_is_covered():
    words = ("render", "view", "path", "orbit", "convert", "cut", "select", "sample", "triangulate", "voronoi",
             "interpolate", "metrics", "normals", "reconstruct", "simplify", "lod", "subdivide", "smooth",
             "transform", "remesh", "skeleton")
    have = {(tuple(w for w in c[0] if w in words), c[1]) for c in CASES}
    found = set(_numeric_options(cli.build_parser()))
    assert found, "no numeric options found"
    assert found <= have, f"numeric options without a negative-value case: {sorted(found - have)}"


def test_issue_examples_end_to_end(shared_data, tmp_path, capsys):
    """Command lines like the bug report's run: the bunny rendered from azimuth -60°, and the head volume cut
    by a plane given with a negative first coefficient (-x + 50 = 0, inside the volume: a non-empty mesh)."""
    out = tmp_path / "bunny.png"
    rc = cli.main(["render", str(shared_data / "stanford-bunny.obj"), "-o", str(out), "--size", "96x72",
                   "--camera", "-60,25,2.6"])
    assert rc == 0, capsys.readouterr().err
    from PIL import Image
    img = np.asarray(Image.open(out))
    assert img.shape == (72, 96, 3) and (img != img[0, 0]).any(axis=2).mean() > 0.05
    ply = tmp_path / "c.ply"
    rc = cli.main(["cut", str(shared_data / "headsq" / "quarter.nhdr"), "-o", str(ply), "--plane", "-1,0,0,50"])
    res = capsys.readouterr()
    assert rc == 0, res.err
    assert "TriangleMesh" in res.out and " 0 cells" not in res.out and ply.stat().st_size > 0
