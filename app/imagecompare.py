"""Golden-image comparison for screenshot tests.

``compare_to_golden(image, golden_path, max_channel_diff=8, max_fraction=0.005)`` passes when at most
``max_fraction`` of the pixels differ from the golden image by more than ``max_channel_diff`` in any
channel. On failure it writes ``<name>.actual.png`` and ``<name>.diff.png`` (differences amplified) to
``failure_dir`` and raises ``AssertionError`` with the measured numbers. Golden files are (re)written only
when ``regenerate`` is true or the environment has ``SPLATVIEW_REGENERATE_GOLDEN=1`` (pytest:
``--regenerate-golden``).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Comparison:
    """The measured difference of two images: the largest channel difference, the fraction of pixels over
    the limit, the PSNR in dB, and whether the comparison passed."""

    max_diff: int
    fraction_over: float
    psnr: float
    passed: bool


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Peak signal-to-noise ratio of two uint8 images.

    Parameters
    ----------
    a, b : numpy.ndarray, shape (H, W, C) uint8
        The images (same shape).
    mask : numpy.ndarray, shape (H, W) bool, optional
        Only these pixels count.

    Returns
    -------
    float
        PSNR in dB (``inf`` for identical images).
    """
    d = a.astype(np.float64) - b.astype(np.float64)
    if mask is not None:
        d = d[mask]
    mse = float(np.mean(d * d)) if d.size else 0.0
    return float("inf") if mse == 0 else 10.0 * np.log10(255.0 ** 2 / mse)


def compare(a: np.ndarray, b: np.ndarray, max_channel_diff: int = 8, max_fraction: float = 0.005) -> Comparison:
    """Compare two images with a tolerance.

    Parameters
    ----------
    a, b : numpy.ndarray, shape (H, W, C) uint8
        The images; different shapes never pass.
    max_channel_diff : int
        A pixel differs when any channel differs by more than this.
    max_fraction : float
        The comparison passes when at most this fraction of the pixels differ.

    Returns
    -------
    Comparison
    """
    if a.shape != b.shape:
        return Comparison(255, 1.0, 0.0, False)
    d = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=-1)
    frac = float((d > max_channel_diff).mean())
    return Comparison(int(d.max()), frac, psnr(a, b), frac <= max_fraction)


def compare_to_golden(image: np.ndarray, golden_path, *, max_channel_diff: int = 8, max_fraction: float = 0.005,
                      regenerate: bool | None = None, failure_dir=None) -> Comparison:
    """Compare an image with a golden PNG (see the module docstring), or rewrite the golden file.

    Parameters
    ----------
    image : numpy.ndarray, shape (H, W, C) uint8
        The rendered image.
    golden_path : str or Path
        The golden PNG.
    max_channel_diff, max_fraction
        The tolerance, as in :func:`compare`.
    regenerate : bool, optional
        Write ``image`` as the golden file instead of comparing; None: ``SPLATVIEW_REGENERATE_GOLDEN=1``.
    failure_dir : str or Path, optional
        Where the actual and diff images go on failure (default ``_failures`` beside the golden folder).

    Returns
    -------
    Comparison
        When it passed (or was regenerated).

    Raises
    ------
    AssertionError
        When the golden file is missing or the images differ beyond the tolerance.
    """
    from PIL import Image

    golden_path = Path(golden_path)
    if regenerate is None:
        regenerate = os.environ.get("SPLATVIEW_REGENERATE_GOLDEN", "") == "1"
    if regenerate:
        golden_path.parent.mkdir(parents=True, exist_ok=True)
        from splatview.algorithms.io import atomic_write
        with atomic_write(golden_path) as f:
            Image.fromarray(image).save(f, format="PNG")
        return Comparison(0, 0.0, float("inf"), True)
    if not golden_path.exists():
        raise AssertionError(f"golden image {golden_path} is missing: run with --regenerate-golden to create it")
    golden = np.asarray(Image.open(golden_path))
    if golden.shape[-1] != image.shape[-1]:
        golden = golden[..., : image.shape[-1]]
    res = compare(image, golden, max_channel_diff, max_fraction)
    if not res.passed:
        out = Path(failure_dir) if failure_dir else golden_path.parent.parent / "_failures"
        out.mkdir(parents=True, exist_ok=True)
        Image.fromarray(image).save(out / f"{golden_path.stem}.actual.png")
        if golden.shape == image.shape:
            diff = np.clip(np.abs(image.astype(np.int16) - golden.astype(np.int16)) * 8, 0, 255).astype(np.uint8)
            Image.fromarray(diff).save(out / f"{golden_path.stem}.diff.png")
        raise AssertionError(
            f"{golden_path.name}: {res.fraction_over:.2%} of pixels differ by more than {max_channel_diff} "
            f"(allowed {max_fraction:.2%}); max diff {res.max_diff}, PSNR {res.psnr:.1f} dB; see {out}")
    return res
