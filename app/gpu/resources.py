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

    def add(self, obj):
        self._objects[id(obj)] = obj
        return obj

    def release(self, obj) -> None:
        if obj is None:
            return
        if self._objects.pop(id(obj), None) is not None:
            obj.release()

    def release_all(self) -> None:
        for obj in list(self._objects.values()):
            obj.release()
        self._objects.clear()

    @property
    def live(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for o in self._objects.values():
            k = type(o).__name__
            counts[k] = counts.get(k, 0) + 1
        return counts

    @property
    def total(self) -> int:
        return len(self._objects)

    # creation helpers -----------------------------------------------------------------------
    def buffer(self, data=None, reserve: int = 0, dynamic: bool = False) -> moderngl.Buffer:
        if data is not None and hasattr(data, "tobytes"):
            data = data.tobytes() if data.nbytes else b"\0" * 4
        return self.add(self.ctx.buffer(data, reserve=reserve, dynamic=dynamic))

    def texture(self, *args, **kw) -> moderngl.Texture:
        return self.add(self.ctx.texture(*args, **kw))

    def texture3d(self, *args, **kw) -> moderngl.Texture3D:
        return self.add(self.ctx.texture3d(*args, **kw))

    def depth_texture(self, *args, **kw) -> moderngl.Texture:
        return self.add(self.ctx.depth_texture(*args, **kw))

    def framebuffer(self, *args, **kw) -> moderngl.Framebuffer:
        return self.add(self.ctx.framebuffer(*args, **kw))

    def program(self, vertex_shader: str, fragment_shader: str) -> moderngl.Program:
        return self.add(self.ctx.program(vertex_shader=vertex_shader, fragment_shader=fragment_shader))

    def vertex_array(self, program, content, index_buffer=None) -> moderngl.VertexArray:
        return self.add(self.ctx.vertex_array(program, content, index_buffer=index_buffer, skip_errors=True))
