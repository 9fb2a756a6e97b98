"""GPU data of one layer: the buffers, textures and vertex arrays its pass uploads from the layer's
render geometry (:mod:`splatview.app.render_geometry`). No geometry is computed here; a GpuLayer is
built again only when the geometry's key changes. One owner per object, freed by ``release()``."""
from __future__ import annotations

from typing import Callable

import moderngl
import numpy as np

from ..render_geometry import RenderGeometry
from .resources import Tracker


class GpuLayer:
    """Uploaded arrays of one :class:`RenderGeometry`, created on first use and kept until ``release()``.

    Parameters
    ----------
    tracker : Tracker
        Owner of every GL object created here.
    geometry : RenderGeometry
        What is uploaded (kept: passes read counts, radii and coloring from it).
    key : tuple
        :func:`~splatview.app.render_geometry.geometry_key` it was built for.
    """

    def __init__(self, tracker: Tracker, geometry: RenderGeometry, key: tuple):
        self.t = tracker
        self.geometry = geometry
        self.key = key
        self.buffers: dict[str, object] = {}
        self.textures: dict[str, object] = {}
        self.vaos: dict[tuple, object] = {}
        self.state: dict[str, object] = {}          # what a pass last wrote into a dynamic buffer

    def buffer(self, name: str, data: np.ndarray | None = None, reserve: int = 0) -> moderngl.Buffer:
        """The buffer ``name``, uploaded from ``data`` (or ``reserve`` bytes) the first time it is asked for.

        Parameters
        ----------
        name : str
        data : array, optional
            Any shape and dtype; uploaded as contiguous bytes.
        reserve : int
            Bytes to allocate when there is no ``data`` (a dynamic buffer the pass writes).

        Returns
        -------
        moderngl.Buffer
        """
        b = self.buffers.get(name)
        if b is None:
            b = self.buffers[name] = self.t.buffer(np.ascontiguousarray(data) if data is not None else None,
                                                   reserve=reserve)
        return b

    def texture(self, name: str, make: Callable[[Tracker], object]) -> object:
        """The texture ``name``, created by ``make(tracker)`` the first time it is asked for.

        Parameters
        ----------
        name : str
        make : callable
            ``make(tracker)`` creates the texture through the tracker (so ``release()`` frees it).

        Returns
        -------
        object
            What ``make`` returned on the first call (a ``moderngl.Texture`` or ``Texture3D``).
        """
        tex = self.textures.get(name)
        if tex is None:
            tex = self.textures[name] = make(self.t)
        return tex

    def vao(self, program, kind: str, content: Callable[[], list], index: str | None = None) -> moderngl.VertexArray:
        """The vertex array of ``program`` for ``kind``, built from ``content()`` once.

        Parameters
        ----------
        program : ShaderProgram
        kind : str
            Which binding of the buffers (a pass may bind them in several ways).
        content : callable
            Returns moderngl's vertex-array content list ``[(buffer, format, attribute...), ...]``.
        index : str, optional
            Name of the index buffer.

        Returns
        -------
        moderngl.VertexArray
        """
        key = (id(program.gl), kind)
        v = self.vaos.get(key)
        if v is None:
            ib = self.buffers[index] if index else None
            v = self.vaos[key] = self.t.vertex_array(program.gl, content(), index_buffer=ib)
        return v

    def release(self) -> None:
        """Free every vertex array, buffer and texture of this layer and forget the dynamic-buffer state."""
        for group in (self.vaos, self.buffers, self.textures):
            for o in group.values():
                self.t.release(o)
            group.clear()
        self.state.clear()
