"""isval_sym: prove and check importance samplers against their claimed pdf.

For an injective, piecewise-smooth sample transform ``T: [0,1)^n -> X`` with
claimed density ``pdf``, change of variables gives, at every ``u``,

    sqrt(det(J_T(u)^T J_T(u))) * pdf(T(u)) = p_in(u)      (p_in = 1 for uniform u).

The package proves that identity symbolically from a YAML spec, falls back to
QMC numerics, checks normalisation and global coverage, generates reference C
and numpy code, and checks hand-written implementations by finite differences.
"""
from __future__ import annotations

__version__ = "0.1.0"


def check_impl(*args, **kwargs):  # noqa: ANN002, ANN003 - thin re-export
    """Check a hand-written implementation; see :func:`isval_sym.impl.check_impl`."""
    from .impl import check_impl as _check_impl
    return _check_impl(*args, **kwargs)


__all__ = ["check_impl", "__version__"]
