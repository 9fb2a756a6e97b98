"""Benchmark: grids from scattered points, ours next to scipy (Qhull) and Shewchuk's Triangle in the same
run, on the same data — one table.

    .venv/bin/python bench/triangulate.py [--quick] [--only 2d,3d,quality,interpolate] [--markdown OUT.md]

Rows come from the section modules beside this script:

* ``_triangulate_2d``      Delaunay 2-D of 10^5 and 10^6 uniform points (triangle counts compared);
* ``_triangulate_3d``      Delaunay 3-D of 10^5 and 10^6 uniform points (tetrahedron counts, volume);
* ``_triangulate_quality`` quality meshing of the 600-point centre-dense cloud at 30° and of a PSLG
  with holes (time, Steiner points, min angle);
* ``_interpolate``         scattered-data interpolation (time and RMS error on a smooth function).

``--quick`` asks the sections that take it for their small sizes only. Times are each section's best
of a few runs after a warm-up run (numba compilation and cache loading excluded).
``triangle`` is a non-commercial library: it is a benchmark oracle here (the ``bench`` extra),
never a dependency of splatview.
"""
from __future__ import annotations

import argparse
import importlib
import inspect
import os
import platform
import sys
from pathlib import Path

SECTIONS = {"2d": "_triangulate_2d", "3d": "_triangulate_3d", "quality": "_triangulate_quality",
            "interpolate": "_interpolate"}
COLUMNS = ("case", "ours (s)", "scipy (s)", "triangle (s)", "ours / best anchor", "ours: quality",
           "anchor: quality", "note")


def _fmt_time(t) -> str:
    if t is None:
        return "—"
    return f"{t:.4f}" if t < 0.1 else f"{t:.3f}" if t < 10 else f"{t:.1f}"


def _ratio(row) -> str:
    anchors = [t for t in (row.get("scipy_s"), row.get("triangle_s")) if t]
    if not anchors or not row.get("ours_s"):
        return "—"
    return f"{row['ours_s'] / min(anchors):.2f}"


def table(rows: list[dict]) -> str:
    """Markdown table of the section rows.

    Parameters
    ----------
    rows : list of dict
        Keys ``case``, ``ours_s``, ``scipy_s``, ``triangle_s``, ``ours_quality``, ``anchor_quality``, ``note``.

    Returns
    -------
    str
    """
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        cells = [r["case"], _fmt_time(r.get("ours_s")), _fmt_time(r.get("scipy_s")), _fmt_time(r.get("triangle_s")),
                 _ratio(r), r.get("ours_quality") or "", r.get("anchor_quality") or "", r.get("note") or ""]
        lines.append("| " + " | ".join(str(c) for c in cells) + " |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only")
    ap.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections: " + ", ".join(SECTIONS))
    ap.add_argument("--markdown", help="also write the table to this file")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    rows = []
    for key in args.only.split(","):
        key = key.strip()
        if key not in SECTIONS:
            ap.error(f"unknown section {key!r} (known: {', '.join(SECTIONS)})")
        mod = importlib.import_module(SECTIONS[key])
        print(f"running {key} ...", file=sys.stderr, flush=True)
        takes_quick = "quick" in inspect.signature(mod.rows).parameters
        rows += mod.rows(quick=args.quick) if takes_quick else mod.rows()
    head = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
            f"{platform.python_version()}")
    out = head + "\n\n" + table(rows)
    print(out)
    if args.markdown:
        Path(args.markdown).write_text(out + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
