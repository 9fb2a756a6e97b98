"""Render tests run headless (EGL on Mesa llvmpipe, OSMesa as fallback) at fixed sizes and seeds."""
import pytest


@pytest.fixture(scope="session")
def renderer():
    from splatview.app.api import headless_renderer
    from splatview.app.gpu.context import GLUnavailable
    try:
        return headless_renderer()
    except GLUnavailable as exc:
        pytest.skip(f"no headless OpenGL: {exc}")
