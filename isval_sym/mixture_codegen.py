"""Reference code for a multi-lobe spec: the whole sampler and one file per branch.

``<name>`` is ``mixture.flat_spec``: ``<name>_sample(u)`` selects branch i where
``c_{i-1} <= s < c_i``, remaps ``t = (s - c_{i-1})/w_i`` and applies branch i's map;
``<name>_pdf`` is the mixture ``Σ_i q_i``; ``<name>_jacobian`` is ``|det J|`` of the branch
selected at u.  ``<name>__<label>`` is ``mixture.branch_spec(i)``: the branch's map of its
own inputs ``(t, v)``, its contribution ``q_i`` as ``_pdf`` and ``|det J_i|``; its header's
identity (with input density ``w_i``) is the branch's.  Every file is rendered by the
single-map code generator, so it is deterministic and strict C99 like the rest.
"""
from __future__ import annotations

import re
from typing import Any, Callable, Sequence

from .mixture import Mixture, branch_spec, flat_spec

_C_IDENTITY = "Identity the pair must satisfy: jacobian(u) * w(x) * pdf(x) = p_in(u) at x = sample(u)."
_PY_IDENTITY = re.compile(r"The pair satisfies jacobian\(u\) \* w\(x\) \* pdf\(x\) = p_in\(u\) at\s+x = sample\(u\);")


def _mixture_note(mix: Mixture, prefix: str) -> str:
    names = ", ".join(f"{mix.name}__{b.label}" for b in mix.branches)
    return (f"Multi-lobe sampler ({len(mix.branches)} branches, selected by {mix.selector}): pdf is the "
            f"mixture sum of the branch contributions q_i, and per branch i (the one selected at u) "
            f"jacobian(u) * w(x) * q_i(x) = w_i(u) at x = sample(u); q_i and branch i's own map are in "
            f"{names}.").replace("\n", "\n" + prefix)


def annotate(text: str, mix: Mixture, lang: str) -> str:
    """The single-map identity sentence replaced by the mixture's (it does not hold for the whole map)."""
    if lang == "c":
        if _C_IDENTITY not in text:
            raise RuntimeError("codegen template changed: the identity sentence of the C header was not found")
        return text.replace(_C_IDENTITY, _mixture_note(mix, " * "))
    new, k = _PY_IDENTITY.subn(_mixture_note(mix, "").rstrip(".") + ";", text, count=1)
    if k != 1:
        raise RuntimeError("codegen template changed: the identity sentence of the numpy module was not found")
    return new


def render_mixture(mix: Mixture, langs: Sequence[str], prepare: Callable[[Any], Any],
                   render: Callable[[Any, Any, str], str]) -> list[tuple[str, dict[str, str]]]:
    """``[(file stem, {lang: text})]``: the whole sampler, then each branch."""
    flat = flat_spec(mix)
    prep = prepare(flat)
    out = [(mix.name, {lang: annotate(render(flat, prep, lang), mix, lang) for lang in langs})]
    for i, b in enumerate(mix.branches):
        spec = branch_spec(mix, i)
        bp = prepare(spec)
        out.append((spec.name, {lang: render(spec, bp, lang) for lang in langs}))
    return out
