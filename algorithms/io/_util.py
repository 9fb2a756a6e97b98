"""Shared helpers for readers: allocation guards against lying headers."""
from __future__ import annotations

from ..datasets import DatasetError

MAX_ALLOC_BYTES = 8 * 1024**3  # never allocate more than this for one array from a header's claim


def check_alloc(path, what: str, count: int, itemsize: int, available: int | None = None) -> None:
    """Refuse a header's element count that cannot be backed by the file (``available`` bytes)
    or would exceed :data:`MAX_ALLOC_BYTES`."""
    if count < 0:
        raise DatasetError(f"{path}: {what}: negative count {count}")
    need = count * itemsize
    if need > MAX_ALLOC_BYTES:
        raise DatasetError(f"{path}: {what}: header claims {count} elements ({need} bytes), over the limit")
    if available is not None and need > available:
        raise DatasetError(f"{path}: {what}: header claims {count} elements ({need} bytes) "
                           f"but only {available} bytes remain in the file")
