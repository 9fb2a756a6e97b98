"""Parameter specs of the technique registries (reconstruction methods, mesh operations).

A :class:`Param` names one keyword of a technique's Dataset wrapper, its type, its help line, its range and
its fixed default; :meth:`Param.check` converts a value given from the command line, the viewer or Python and
raises :class:`~splatview.algorithms.core.datasets.DatasetError` naming the technique and the parameter.
:func:`find_param` looks one up by name in a spec's parameters.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .datasets import DatasetError
from .validate import integer

__all__ = ["Param", "find_param"]


@dataclass(frozen=True)
class Param:
    """One parameter of a technique.

    ``kind`` is ``"int"``, ``"float"``, ``"floats"`` (an increasing tuple, such as ball-pivoting radii, given
    as a sequence or one comma-separated string), ``"choice"`` (a string; ``choices`` lists the fixed ones,
    ``free`` admits any other string, such as a point attribute's name) or ``"names"`` (a tuple of names,
    given as a sequence or one comma-separated string); ``lo`` / ``hi`` bound numbers (inclusive);
    ``positive`` asks for a number > 0; ``allow_inf`` admits ``inf`` (the alpha shape's convex hull);
    ``optional`` admits ``None`` (the technique chooses or the value is derived from the data), which
    interfaces show as ``none``; ``fixed`` is the default when the data does not derive one; ``hint`` is a
    value an interface may offer in place of ``None``.
    """

    name: str
    kind: str
    help: str
    fixed: Any = None
    lo: float | None = None
    hi: float | None = None
    positive: bool = False
    allow_inf: bool = False
    optional: bool = False
    none: str = "auto"
    hint: Any = None
    choices: tuple[str, ...] = ()
    free: bool = False

    def check(self, value, who: str) -> Any:
        """The value converted to the parameter's type, checked against its range.

        Parameters
        ----------
        value : object
            An int, a float, a sequence of floats (or a comma-separated string) for ``"floats"``, a string for
            ``"choice"``, names for ``"names"``, or None.
        who : str
            The technique, as error messages name it.

        Returns
        -------
        int, float, tuple of float, str, tuple of str or None

        Raises
        ------
        DatasetError
            Naming the parameter (underscores read as spaces) and what it must be.
        """
        name = f"{who}: {self.name.replace('_', ' ')}"
        if value is None:
            if self.optional:
                return None
            raise DatasetError(f"{name} needs a value")
        if self.kind == "names":
            names = value.split(",") if isinstance(value, str) else value
            try:
                names = tuple(str(n).strip() for n in names if str(n).strip())
            except TypeError:
                raise DatasetError(f"{name} must be names separated by commas, got {value!r}") from None
            if not names and not self.optional:
                raise DatasetError(f"{name} needs at least one name")
            return names or None
        if self.kind == "choice":
            if not isinstance(value, str) or not value or (value not in self.choices and not self.free):
                raise DatasetError(f"{name} must be one of {', '.join(self.choices)}"
                                   f"{' or an attribute name' if self.free else ''}, got {value!r}")
            return value
        if self.kind == "int":
            return integer(name, value, lo=None if self.lo is None else int(self.lo),
                           hi=None if self.hi is None else int(self.hi))
        if self.kind == "floats":
            if isinstance(value, str):
                value = [v for v in value.split(",") if v.strip()]
            try:
                vals = tuple(float(v) for v in np.atleast_1d(np.asarray(value, dtype=object)).tolist())
            except (TypeError, ValueError):
                raise DatasetError(f"{name} must be numbers, got {value!r}") from None
            if not vals:
                raise DatasetError(f"{name} needs at least one number")
            for v in vals:
                self._check_float(v, name)
            if any(b <= a for a, b in zip(vals, vals[1:])):
                raise DatasetError(f"{name} must increase, got {', '.join(f'{v:g}' for v in vals)}")
            return vals
        if isinstance(value, (bool, np.bool_, str, bytes)):
            raise DatasetError(f"{name} must be a number, got {value!r}")
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise DatasetError(f"{name} must be a number, got {value!r}") from None
        return self._check_float(v, name)

    def _check_float(self, v: float, name: str) -> float:
        if math.isnan(v) or (math.isinf(v) and not (self.allow_inf and v > 0)):
            raise DatasetError(f"{name} must be a finite number{' (or inf)' if self.allow_inf else ''}, got {v!r}")
        if self.positive and v <= 0:
            raise DatasetError(f"{name} must be a number > 0, got {v:g}")
        if self.lo is not None and v < self.lo:
            raise DatasetError(f"{name} must be >= {self.lo:g}, got {v:g}")
        if self.hi is not None and v > self.hi:
            raise DatasetError(f"{name} must be <= {self.hi:g}, got {v:g}")
        return v


def find_param(params: tuple[Param, ...], name: str, who: str) -> Param:
    """The parameter called ``name`` among a technique's parameters.

    Parameters
    ----------
    params : tuple of Param
        The technique's parameters.
    name : str
        The parameter looked for.
    who : str
        The technique, as the error message names it.

    Returns
    -------
    Param

    Raises
    ------
    DatasetError
        For a name the technique does not take, naming the ones it does.
    """
    for p in params:
        if p.name == name:
            return p
    have = ", ".join(p.name for p in params) or "none"
    raise DatasetError(f"{who}: unknown parameter {name!r} (it takes: {have})")
