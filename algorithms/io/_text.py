"""One-pass scanner for whitespace-separated numbers in text (ASCII PLY, OFF, XYZ / PTS bodies).

:func:`scan` walks the bytes once in a numba kernel (``cache=True``) and returns, per line, how many
tokens it holds and, per token, its value as float64 and a flag: parsed, not a number, and whether it is
written as an integer (``-?[0-9]+``). Decimal tokens whose digits form an integer up to 2**53 and whose
power of ten lies within 1e±22 (everything ``%.7g`` / ``%.9g`` writes) are converted exactly by one correctly rounded
multiplication or division; longer ones (``%.17g``) and huge exponents go through numpy's own
correctly rounded conversion, gathered into one string. The result equals ``float(token)`` for every
accepted token. Accepted: ``[+-]digits[.digits][(e|E)[+-]digits]``, ``.5``, ``5.``, and ``nan``, ``inf``,
``infinity`` in any case with an optional sign; anything else (``1_0``, hex, ``1d5``, stray letters) is
not a number.
"""
from __future__ import annotations

import numpy as np
from numba import njit

OK, SLOW, BAD = 0, 1, 2          # flags & 3
INT = 4                          # flags & INT: the token is written as an integer

_P10 = np.array([10.0 ** k for k in range(23)])   # exact in float64 up to 1e22


@njit(cache=True, nogil=True, inline="always")
def _is_space(c, commas):
    return c == 32 or (9 <= c <= 13) or (commas and c == 44)


@njit(cache=True, nogil=True)
def _lower(c):
    return c + 32 if 65 <= c <= 90 else c


@njit(cache=True, nogil=True)
def _word(u, i, end, w):
    """Whether ``u[i:end]`` equals the lower-case ASCII word ``w`` ignoring case."""
    if end - i != len(w):
        return False
    for k in range(len(w)):
        if _lower(u[i + k]) != w[k]:
            return False
    return True


@njit(cache=True, nogil=True)
def _special(u, t, end, neg, nan_w, inf_w, infinity_w):
    """nan / inf / infinity (any case) or not a number."""
    if _word(u, t, end, nan_w):
        return np.nan, OK
    if _word(u, t, end, inf_w) or _word(u, t, end, infinity_w):
        return (-np.inf if neg else np.inf), OK
    return 0.0, BAD


@njit(cache=True, nogil=True)
def _grow(vals, flags):
    v = np.empty(2 * len(vals), vals.dtype)
    f = np.empty(2 * len(flags), flags.dtype)
    v[:len(vals)] = vals
    f[:len(flags)] = flags
    return v, f


@njit(cache=True, nogil=True)
def _scan_into(u, i, line, k, cls, line_ntok, vals, flags, p10, nan_w, inf_w, infinity_w):
    """Tokens from byte ``i`` (on ``line``) into ``vals`` / ``flags`` from slot ``k`` until the text or the
    slots run out: (i, line, k, slow, bad). The arrays are never reassigned here, which keeps the loop fast."""
    n = len(u)
    cap = len(vals)
    nslow = 0
    nbad = 0
    while i < n:
        c = u[i]
        t = cls[c]
        if t == 1:
            i += 1
            continue
        if t == 2:
            line += 1
            i += 1
            continue
        if t == 3:
            while i < n and u[i] != 10:
                i += 1
            continue
        if k == cap:
            break
        # one token: [+-]digits[.digits][(e|E)[+-]digits]
        s = i
        neg = c == 45
        plus = c == 43
        if neg or plus:
            i += 1
        mant = 0        # int64: at most 18 significant digits
        nd = 0
        dexp = 0
        digits = 0
        lost = False    # non-zero digits beyond what mant holds
        while i < n:
            d = np.int64(u[i]) - 48
            if d < 0 or d > 9:
                break
            digits += 1
            if nd < 18:
                mant = mant * 10 + d
                nd += mant != 0
            else:
                dexp += 1
                if d != 0:
                    lost = True
            i += 1
        is_int = digits > 0 and not plus
        if i < n and u[i] == 46:
            is_int = False
            i += 1
            while i < n:
                d = np.int64(u[i]) - 48
                if d < 0 or d > 9:
                    break
                digits += 1
                if nd < 18:
                    mant = mant * 10 + d
                    nd += mant != 0
                    dexp -= 1
                elif d != 0:
                    lost = True
                i += 1
        bad = digits == 0
        if not bad and i < n and (u[i] == 101 or u[i] == 69):
            is_int = False
            i += 1
            eneg = False
            if i < n and (u[i] == 45 or u[i] == 43):
                eneg = u[i] == 45
                i += 1
            e = 0
            ed = 0
            while i < n:
                d = np.int64(u[i]) - 48
                if d < 0 or d > 9:
                    break
                if e < 100000:
                    e = e * 10 + d
                ed += 1
                i += 1
            if ed == 0:
                bad = True
            elif eneg:
                dexp -= e
            else:
                dexp += e
        # the token must end here
        while i < n and cls[u[i]] == 0:
            bad = True
            i += 1
        f = INT if is_int else OK
        v = 0.0
        if bad:
            f = BAD
            if digits == 0:
                v, f = _special(u, s + 1 if (neg or plus) else s, i, neg, nan_w, inf_w, infinity_w)
        elif mant == 0:
            v = -0.0 if neg else 0.0
        elif lost or mant > 9007199254740992 or dexp > 22 or dexp < -22:
            f |= SLOW
        else:
            v = float(mant)
            v = v * p10[dexp] if dexp >= 0 else v / p10[-dexp]
            if neg:
                v = -v
        vals[k] = v
        flags[k] = f
        if f & 3 != 0:
            if f & 3 == SLOW:
                nslow += 1
            else:
                nbad += 1
        line_ntok[line] += 1
        k += 1
    return i, line, k, nslow, nbad


@njit(cache=True, nogil=True)
def _scan(u, nlines, comment, commas, p10, nan_w, inf_w, infinity_w):
    n = len(u)
    cls = np.zeros(256, np.uint8)       # 0: part of a token, 1: white space, 2: newline, 3: comment
    for b in (9, 11, 12, 13, 32):
        cls[b] = 1
    if commas:
        cls[44] = 1
    cls[10] = 2
    if comment >= 0:
        cls[comment] = 3
    line_ntok = np.zeros(nlines, np.int64)
    cap = n // 6 + 16                   # tokens with their separators take 6 bytes or more as a rule; else grown
    vals = np.empty(cap, np.float64)
    flags = np.empty(cap, np.uint8)
    i, line, k, nslow, nbad = 0, 0, 0, 0, 0
    while True:
        i, line, k, s, b = _scan_into(u, i, line, k, cls, line_ntok, vals, flags, p10, nan_w, inf_w, infinity_w)
        nslow += s
        nbad += b
        if i >= n:
            break
        vals, flags = _grow(vals, flags)
    if 2 * k < len(vals):               # long tokens: give the memory back
        return line_ntok, vals[:k].copy(), flags[:k].copy(), nslow, nbad
    return line_ntok, vals[:k], flags[:k], nslow, nbad


@njit(cache=True, nogil=True)
def _gather_slow(u, comment, commas, flags, nslow, size):
    """The SLOW tokens copied into one space-separated buffer (for one exact bulk conversion) and their
    token indices."""
    out = np.empty(size, np.uint8)
    idx = np.empty(nslow, np.int64)
    n = len(u)
    k = 0
    j = 0
    o = 0
    i = 0
    while i < n:
        c = u[i]
        if c == 10 or _is_space(c, commas):
            i += 1
            continue
        if c == comment:
            while i < n and u[i] != 10:
                i += 1
            continue
        s = i
        while i < n and u[i] != 10 and u[i] != comment and not _is_space(u[i], commas):
            i += 1
        if flags[k] & 3 == SLOW:
            for q in range(s, i):
                out[o] = u[q]
                o += 1
            out[o] = 32
            o += 1
            idx[j] = k
            j += 1
        k += 1
    return out[:o], idx


_WORDS = tuple(np.frombuffer(w, np.uint8).copy() for w in (b"nan", b"inf", b"infinity"))


def scan(data: bytes, comment: bytes | None = None, commas: bool = False):
    """Tokenize and convert ``data``.

    Parameters
    ----------
    data : the text, lines separated by ``\\n`` (``\\r`` counts as white space).
    comment : one byte that starts a comment running to the end of its line, or None.
    commas : whether commas separate tokens like white space.

    Returns
    -------
    line_ntok : (L,) int64, tokens on each of the ``L = data.count(b"\\n") + 1`` lines.
    vals : (T,) float64, every token's value (0 where it is not a number).
    flags : (T,) uint8, ``flags & 3`` is :data:`OK` or :data:`BAD`; ``flags & INT`` marks integer syntax.
    nbad : number of tokens that are not numbers.
    nul : byte offset of the first NUL byte, or -1.
    """
    u = np.frombuffer(data, np.uint8)
    com = comment[0] if comment else -1
    line_ntok, vals, flags, nslow, nbad = _scan(u, data.count(b"\n") + 1, com, commas, _P10, *_WORDS)
    nul = data.find(b"\x00")
    if nslow:
        buf, idx = _gather_slow(u, com, commas, flags, nslow, len(u) + nslow)
        exact = np.fromstring(buf.tobytes().decode("ascii"), sep=" ")
        if len(exact) != nslow:  # cannot happen: every SLOW token has plain decimal syntax
            raise ValueError("number conversion lost tokens")
        vals[idx] = exact
        flags[idx] &= np.uint8(INT)
    return line_ntok, vals, flags, nbad, nul
