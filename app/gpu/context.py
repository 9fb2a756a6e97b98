"""OpenGL contexts: a glfw window's, or headless through EGL (Mesa llvmpipe without a GPU, the vendor
driver with one), with OSMesa as fallback.

Rendering always goes to an offscreen framebuffer owned by the renderer, so window, screenshot and
headless output share one code path. ``SPLATVIEW_GL_BACKEND=egl|osmesa`` forces a headless backend.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import os
from collections import deque

import moderngl

REQUIRED_GL = 330

__all__ = ["GLUnavailable", "headless_context", "attach_current_context", "gl_info"]


class GLUnavailable(RuntimeError):
    """No OpenGL context could be created; the message names what to install."""


_HINT = ("install Mesa's EGL and OSMesa drivers (Debian/Ubuntu: apt-get install libegl1 libegl-mesa0 "
         "libgl1-mesa-dri libosmesa6)")

_cached: dict[str, moderngl.Context] = {}


def _egl() -> moderngl.Context:
    return moderngl.create_context(standalone=True, backend="egl", require=REQUIRED_GL)


class _OSMesaLoader:
    """A glcontext-style loader over an OSMesa core-profile context (ctypes)."""

    OSMESA_RGBA = 0x1908
    GL_UNSIGNED_BYTE = 0x1401

    def __init__(self, width: int = 16, height: int = 16):
        name = ctypes.util.find_library("OSMesa") or "libOSMesa.so.8"
        try:
            lib = ctypes.CDLL(name)
        except OSError:
            try:
                lib = ctypes.CDLL("libOSMesa.so.6")
            except OSError as exc:
                raise GLUnavailable(f"OSMesa not found ({exc})") from None
        self.lib = lib
        lib.OSMesaCreateContextAttribs.restype = ctypes.c_void_p
        lib.OSMesaCreateContextAttribs.argtypes = [ctypes.POINTER(ctypes.c_int), ctypes.c_void_p]
        lib.OSMesaMakeCurrent.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int, ctypes.c_int, ctypes.c_int]
        lib.OSMesaGetProcAddress.restype = ctypes.c_void_p
        lib.OSMesaGetProcAddress.argtypes = [ctypes.c_char_p]
        lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
        # OSMESA_FORMAT, RGBA, DEPTH_BITS 24, PROFILE core, MAJOR 3, MINOR 3, end
        attrs = (ctypes.c_int * 13)(0x22, self.OSMESA_RGBA, 0x30, 24, 0x33, 0x34, 0x36, 3, 0x37, 3, 0, 0, 0)
        self.ctx = lib.OSMesaCreateContextAttribs(attrs, None)
        if not self.ctx:
            raise GLUnavailable("OSMesaCreateContextAttribs failed (no GL 3.3 core profile)")
        self.buf = (ctypes.c_ubyte * (width * height * 4))()
        if not lib.OSMesaMakeCurrent(self.ctx, self.buf, self.GL_UNSIGNED_BYTE, width, height):
            raise GLUnavailable("OSMesaMakeCurrent failed")

    def load_opengl_function(self, name: str) -> int:
        return self.lib.OSMesaGetProcAddress(name.encode()) or 0

    def __enter__(self):
        return None

    def __exit__(self, *args):
        return None

    def release(self):
        if self.ctx:
            self.lib.OSMesaDestroyContext(self.ctx)
            self.ctx = None


def _osmesa() -> moderngl.Context:
    from moderngl import mgl  # type: ignore[attr-defined]  (moderngl's extension module)

    loader = _OSMesaLoader()
    ctx = moderngl.Context.__new__(moderngl.Context)
    ctx.mglo, ctx.version_code = mgl.create_context(context=loader)
    ctx._info = None
    ctx._extensions = None
    ctx.extra = {"osmesa": loader}
    ctx._gc_mode = None
    ctx._objects = deque()
    ctx._screen = ctx.detect_framebuffer(0)
    ctx.fbo = ctx.detect_framebuffer()
    ctx.mglo.fbo = ctx.fbo.mglo
    if ctx.version_code < REQUIRED_GL:
        raise GLUnavailable(f"OSMesa gives GL {ctx.version_code}, need {REQUIRED_GL}")
    return ctx


def headless_context(backend: str | None = None) -> moderngl.Context:
    """A shared headless context (created once per process): EGL first, then OSMesa.

    Parameters
    ----------
    backend : str or None
        ``"egl"``, ``"osmesa"`` or ``"auto"`` (EGL, then OSMesa); None reads ``SPLATVIEW_GL_BACKEND`` and
        defaults to ``"auto"``. One context is cached per backend name.

    Returns
    -------
    moderngl.Context
        A standalone OpenGL 3.3 core context.

    Raises
    ------
    GLUnavailable
        When the backend name is unknown or no backend in the order gives a context; the message lists
        each backend's failure and what to install.
    """
    backend = (backend or os.environ.get("SPLATVIEW_GL_BACKEND") or "auto").lower()
    if backend in _cached:
        return _cached[backend]
    order = {"auto": ["egl", "osmesa"], "egl": ["egl"], "osmesa": ["osmesa"]}.get(backend)
    if order is None:
        raise GLUnavailable(f"unknown GL backend {backend!r} (use egl or osmesa)")
    errors = []
    for b in order:
        try:
            ctx = _egl() if b == "egl" else _osmesa()
        except Exception as exc:  # noqa: BLE001 - collect and report every backend's failure
            errors.append(f"{b}: {str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__}")
            continue
        _cached[backend] = ctx
        return ctx
    raise GLUnavailable("no headless OpenGL 3.3 context (" + "; ".join(errors) + f"); {_HINT}")


def attach_current_context() -> moderngl.Context:
    """A moderngl context over the GL context current on this thread (a glfw / imgui window).

    Returns
    -------
    moderngl.Context
        Not cached: a new wrapper of the current context on every call.

    Raises
    ------
    GLUnavailable
        When no OpenGL 3.3 context is current on this thread.
    """
    try:
        return moderngl.create_context(require=REQUIRED_GL)
    except Exception as exc:  # noqa: BLE001 - moderngl raises plain Exception when no context is current
        raise GLUnavailable(f"cannot use the window's OpenGL context: {exc}") from None


def gl_info(ctx: moderngl.Context) -> str:
    """The renderer and version strings of a context, for logs and ``splatview info``.

    Parameters
    ----------
    ctx : moderngl.Context

    Returns
    -------
    str
        ``"<GL_RENDERER> | <GL_VERSION>"``, ``?`` for an entry the driver does not report.
    """
    info = ctx.info
    return f"{info.get('GL_RENDERER', '?')} | {info.get('GL_VERSION', '?')}"
