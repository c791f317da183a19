"""Build small Spec objects directly, for unit tests that need no YAML."""
from __future__ import annotations

import sympy as sp

from isval_sym.model import Measure, Spec, Support


def mk(inputs, outputs, transform, pdf, *, measure="surface", density=None, domain="sphere",
       box=(), where=(), params=()) -> Spec:
    """A spec with T = ``transform`` (no lets), uniform inputs, and the given measure/support."""
    return Spec(path="<test>", source_sha256="0" * 64, name="t", description="t",
                inputs=tuple(inputs), input_pdf=sp.Integer(1), params=tuple(params), lets=(),
                outputs=tuple(outputs), transform_raw=tuple(transform), transform=tuple(transform),
                measure=Measure(measure, density), pdf=pdf,
                support=Support(domain, tuple(box), tuple(where)))
