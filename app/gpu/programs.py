"""Shader programs with strict uniforms.

A :class:`ShaderProgram` knows the uniforms its GLSL source declares and the names its pass may set.
Setting a name that is neither is a :class:`UniformError`: a typo or a uniform removed from a shader fails
at once instead of being skipped. A declared uniform the compiler dropped because it is unused in this
variant (say ``u_lighting`` in the unlit line program) is set silently — it has no effect either way.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import moderngl
import numpy as np

from splatview import shaders

from .resources import Tracker


class UniformError(LookupError):
    """A uniform set on a program whose source does not declare it (or its pass does not list it)."""


@dataclass(frozen=True, eq=False)
class ProgramSpec:
    """A vertex + fragment shader pair, the uniforms its pass sets on it, and the define sets it is built
    with (each one a program variant; the empty dict is the plain program). Compared and hashed by identity:
each spec is one module-level constant of its pass."""

    vert: str
    frag: str
    uniforms: frozenset[str]
    variants: tuple[dict, ...] = field(default=({},))


def _mat(m: np.ndarray) -> bytes:
    """Row-major numpy matrix (M @ p) -> GLSL column-major bytes."""
    return np.ascontiguousarray(np.asarray(m, np.float32).T).tobytes()


class ShaderProgram:
    """A compiled program of one :class:`ProgramSpec` variant; ``set`` is strict about names."""

    def __init__(self, tracker: Tracker, spec: ProgramSpec, defines: dict | None = None):
        vs, fs = shaders.load(spec.vert, defines), shaders.load(spec.frag, defines)
        self.spec = spec
        self.defines = dict(defines or {})
        self.name = f"{spec.vert} + {spec.frag}" + (f" {self.defines}" if self.defines else "")
        self.declared = shaders.declared_uniforms(vs) | shaders.declared_uniforms(fs)
        self.gl: moderngl.Program = tracker.program(vs, fs)

    @property
    def active(self) -> set[str]:
        """set of str: the uniforms the compiler kept (moderngl members that are uniforms)."""
        return {k for k in self.gl if isinstance(self.gl[k], moderngl.Uniform)}

    def set(self, name: str, value) -> None:
        """Set a uniform: 4x4 arrays as matrices, bytes written as they are, anything else as its value.

        Parameters
        ----------
        name : str
        value : number, bool, tuple, (4, 4) array or bytes

        Raises
        ------
        UniformError
            ``name`` is not among the uniforms the pass lists for this program, or not declared in its
            source (a name declared but optimised away is accepted and ignored).
        """
        if name not in self.spec.uniforms:
            raise UniformError(f"{self.name}: its pass does not list the uniform {name!r} "
                               f"(add it to the ProgramSpec's uniforms)")
        if name not in self.declared:
            raise UniformError(f"{self.name}: no uniform {name!r} is declared in the shader source")
        if name not in self.gl:
            return                                          # declared, optimised away in this variant
        u = self.gl[name]
        if isinstance(value, (bytes, bytearray)):
            u.write(value)
        elif isinstance(value, np.ndarray) and value.shape == (4, 4):
            u.write(_mat(value))
        else:
            u.value = value

    def update(self, values: dict) -> None:
        """Set several uniforms, each as :meth:`set` does (and as strictly).

        Parameters
        ----------
        values : dict of str to value
            Uniform name -> value (number, bool, tuple, (4, 4) array or bytes).
        """
        for k, v in values.items():
            self.set(k, v)
