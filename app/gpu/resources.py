"""GPU object ownership: every buffer, texture, framebuffer, program and vertex array that splatview
creates goes through a :class:`Tracker`, so ``release()`` frees exactly what an owner made and a test can
assert that repeated renders leak nothing (``Tracker.live`` stays constant)."""
from __future__ import annotations

import moderngl


class Tracker:
    """Counts live GL objects created through it (per kind) and releases them on demand."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._objects: dict[int, object] = {}

    def add(self, obj: object) -> object:
        """Track ``obj`` so that ``release`` / ``release_all`` free it.

        Parameters
        ----------
        obj : moderngl object
            Anything with a ``release()`` method.

        Returns
        -------
        object
            ``obj`` itself.
        """
        self._objects[id(obj)] = obj
        return obj

    def release(self, obj: object | None) -> None:
        """Release ``obj`` if it is tracked here (and forget it); None or an untracked object is ignored.

        Parameters
        ----------
        obj : moderngl object or None
        """
        if obj is None:
            return
        if self._objects.pop(id(obj), None) is not None:
            obj.release()

    def release_all(self) -> None:
        """Release every tracked object."""
        for obj in list(self._objects.values()):
            obj.release()
        self._objects.clear()

    @property
    def live(self) -> dict[str, int]:
        """dict of str to int: live objects per moderngl type name (``"Buffer"``, ``"Texture"``, ...)."""
        counts: dict[str, int] = {}
        for o in self._objects.values():
            k = type(o).__name__
            counts[k] = counts.get(k, 0) + 1
        return counts

    @property
    def total(self) -> int:
        """int: number of live objects."""
        return len(self._objects)

    # creation helpers -----------------------------------------------------------------------
    def buffer(self, data=None, reserve: int = 0, dynamic: bool = False) -> moderngl.Buffer:
        """A tracked buffer.

        Parameters
        ----------
        data : array or bytes, optional
            Initial content; an array is uploaded as its bytes, an empty array as 4 zero bytes (GL buffers
            cannot be empty).
        reserve : int
            Bytes to allocate when there is no ``data``.
        dynamic : bool
            Hint that the buffer is rewritten often.

        Returns
        -------
        moderngl.Buffer
        """
        if data is not None and hasattr(data, "tobytes"):
            data = data.tobytes() if data.nbytes else b"\0" * 4
        return self.add(self.ctx.buffer(data, reserve=reserve, dynamic=dynamic))

    def texture(self, *args, **kw) -> moderngl.Texture:
        """A tracked 2-D texture.

        Parameters
        ----------
        *args, **kw
            As ``moderngl.Context.texture`` (``size, components, data, dtype=...``).

        Returns
        -------
        moderngl.Texture
        """
        return self.add(self.ctx.texture(*args, **kw))

    def texture3d(self, *args, **kw) -> moderngl.Texture3D:
        """A tracked 3-D texture.

        Parameters
        ----------
        *args, **kw
            As ``moderngl.Context.texture3d``.

        Returns
        -------
        moderngl.Texture3D
        """
        return self.add(self.ctx.texture3d(*args, **kw))

    def depth_texture(self, *args, **kw) -> moderngl.Texture:
        """A tracked depth texture.

        Parameters
        ----------
        *args, **kw
            As ``moderngl.Context.depth_texture``.

        Returns
        -------
        moderngl.Texture
        """
        return self.add(self.ctx.depth_texture(*args, **kw))

    def framebuffer(self, *args, **kw) -> moderngl.Framebuffer:
        """A tracked framebuffer.

        Parameters
        ----------
        *args, **kw
            As ``moderngl.Context.framebuffer`` (``color_attachments, depth_attachment``).

        Returns
        -------
        moderngl.Framebuffer
        """
        return self.add(self.ctx.framebuffer(*args, **kw))

    def program(self, vertex_shader: str, fragment_shader: str) -> moderngl.Program:
        """A tracked program linked from GLSL sources.

        Parameters
        ----------
        vertex_shader, fragment_shader : str
            Complete GLSL sources (``#version`` line included).

        Returns
        -------
        moderngl.Program
        """
        return self.add(self.ctx.program(vertex_shader=vertex_shader, fragment_shader=fragment_shader))

    def vertex_array(self, program, content, index_buffer=None) -> moderngl.VertexArray:
        """A tracked vertex array; attributes the program does not use are skipped.

        Parameters
        ----------
        program : moderngl.Program
        content : list of tuple
            ``[(buffer, format, attribute...), ...]`` as moderngl takes it.
        index_buffer : moderngl.Buffer, optional

        Returns
        -------
        moderngl.VertexArray
        """
        return self.add(self.ctx.vertex_array(program, content, index_buffer=index_buffer, skip_errors=True))
