"""Atomic file writes: data goes to a temporary file in the target folder, then replaces the target."""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from ..core.datasets import DatasetError


def _target_mode(path: Path) -> int:
    """The existing target's permission bits, else 0666 minus the process umask."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb"):
    """``with atomic_write(p) as f: f.write(...)`` — on any exception the target is untouched."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.exists():
        raise DatasetError(f"{path}: folder {folder} does not exist")
    try:
        # a short name: ".<target>.XXXX.tmp" could exceed the 255-byte name limit for a long target name
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:40]}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise DatasetError(f"{path}: cannot write in folder {folder} ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": "utf-8", "newline": "\n"})) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _target_mode(path))      # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    except OSError as exc:                     # disk full, quota, file size limit: name the target
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise DatasetError(f"{path}: write failed ({exc.strerror or exc}); the target was left as it was") from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
