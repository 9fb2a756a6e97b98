"""GLSL sources of splatview and their loader.

Shader files live next to this module (``*.vert``, ``*.frag``, ``include/*.glsl``) and are found through
``importlib.resources`` whether the package is installed or run from the source tree. ``load`` resolves
``#include "file.glsl"`` lines (once per file), prepends ``#version`` and ``#define`` lines, and caches the
result.

Constants shared by Python and GLSL are Python enums here (:class:`ColorMode`, :class:`Shading`); ``load``
defines each member in every program (``#define COLOR_MODE_SCALAR 2``, ``#define SHADING_PHONG 2``), so
the shaders name them instead of repeating their numbers. :func:`declared_uniforms` lists the uniforms a
program's source declares (the compiler may drop unused ones; the renderer tells the two apart).
"""
from __future__ import annotations

import enum
import functools
import re
from importlib import resources

VERSION = "#version 330 core"
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.M)

__all__ = ["load", "source", "declared_uniforms", "ColorMode", "Shading", "ShaderNotFound"]


class ColorMode(enum.IntEnum):
    """Where an element's base color comes from (``u_color_mode`` in ``include/colormap.glsl``)."""

    ELEMENT = 0     # the per-element color attribute (a_color)
    UNIFORM = 1     # one color for the whole layer (u_color)
    SCALAR = 2      # a scalar through the colormap texture (t_colormap over u_scalar_range)


class Shading(enum.IntEnum):
    """Mesh shading (the ``SHADING`` define of ``mesh.vert`` / ``mesh.frag``)."""

    FLAT = 0
    GOURAUD = 1
    PHONG = 2


_ENUMS = (("COLOR_MODE", ColorMode), ("SHADING", Shading))


def enum_defines() -> str:
    """``#define`` lines for every member of the shared enums.

    Returns
    -------
    str
        One line per member, ``#define COLOR_MODE_UNIFORM 1`` and so on.
    """
    return "".join(f"#define {prefix}_{m.name} {int(m)}\n" for prefix, e in _ENUMS for m in e)


class ShaderNotFound(FileNotFoundError):
    """A shader file (or a file it includes) that the package does not have."""


@functools.lru_cache(maxsize=None)
def source(name: str) -> str:
    """The raw text of a shader file (``"splat.vert"``, ``"include/common.glsl"``).

    Parameters
    ----------
    name : str
        Path relative to this package, ``/``-separated.

    Returns
    -------
    str
        The file's text (cached), includes not expanded.

    Raises
    ------
    ShaderNotFound
        When the package has no such file.
    """
    node = resources.files(__package__)
    for part in name.split("/"):
        node = node / part
    try:
        return node.read_text(encoding="utf-8")
    except (FileNotFoundError, IsADirectoryError):
        raise ShaderNotFound(f"shader {name!r} not found in package {__package__}") from None


def _expand(text: str, seen: set[str]) -> str:
    def repl(m: re.Match) -> str:
        inc = m.group(1)
        path = inc if "/" in inc else f"include/{inc}"
        if path in seen:
            return ""
        seen.add(path)
        return f"// ---- begin {path}\n{_expand(source(path), seen)}\n// ---- end {path}"
    return _INCLUDE.sub(repl, text)


@functools.lru_cache(maxsize=None)
def _load(name: str, defines: tuple[tuple[str, str], ...]) -> str:
    body = _expand(source(name), set())
    defs = "".join(f"#define {k} {v}\n" for k, v in defines)
    return f"{VERSION}\n{enum_defines()}{defs}#line 1\n{body}"


def load(name: str, defines: dict | None = None) -> str:
    """Full GLSL text of ``name`` with includes expanded and ``defines`` (name -> value) applied.

    Parameters
    ----------
    name : str
        Shader file, as for :func:`source`.
    defines : dict, optional
        ``#define`` name -> value; written sorted by name after the enum defines.

    Returns
    -------
    str
        ``#version``, the enum and given defines, ``#line 1``, then the source with each included file
        inlined once (cached per name and defines).

    Raises
    ------
    ShaderNotFound
        When the file or one it includes does not exist.
    """
    items = tuple(sorted((str(k), str(v)) for k, v in (defines or {}).items()))
    return _load(name, items)


_COMMENT = re.compile(r"//[^\n]*|/\*.*?\*/", re.S)
_UNIFORM = re.compile(r"\buniform\s+(?:(?:lowp|mediump|highp)\s+)?\w+\s+(\w+)\s*(?:\[[^\]]*\])?\s*;")


def declared_uniforms(text: str) -> frozenset[str]:
    """Names of the uniforms a GLSL source declares (comments ignored; arrays by their plain name).

    Parameters
    ----------
    text : str
        GLSL source, normally the output of :func:`load` (includes expanded).

    Returns
    -------
    frozenset of str
        Every ``uniform`` declared, whether or not the compiler keeps it active.
    """
    return frozenset(_UNIFORM.findall(_COMMENT.sub("", text)))
