"""GLSL sources of splatview and their loader.

Shader files live next to this module (``*.vert``, ``*.frag``, ``include/*.glsl``) and are found through
``importlib.resources`` whether the package is installed or run from the source tree. ``load`` resolves
``#include "file.glsl"`` lines (once per file), prepends ``#version`` and ``#define`` lines, and caches the
result.
"""
from __future__ import annotations

import functools
import re
from importlib import resources

VERSION = "#version 330 core"
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.M)

__all__ = ["load", "source", "ShaderNotFound"]


class ShaderNotFound(FileNotFoundError):
    pass


@functools.lru_cache(maxsize=None)
def source(name: str) -> str:
    """The raw text of a shader file (``"splat.vert"``, ``"include/common.glsl"``)."""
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
    return f"{VERSION}\n{defs}#line 1\n{body}"


def load(name: str, defines: dict | None = None) -> str:
    """Full GLSL text of ``name`` with includes expanded and ``defines`` (name -> value) applied."""
    items = tuple(sorted((str(k), str(v)) for k, v in (defines or {}).items()))
    return _load(name, items)
