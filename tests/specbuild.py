"""Build small Spec objects directly, for unit tests that need no YAML."""
from __future__ import annotations

import textwrap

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


# A valid spec (polar disk with a radius param) for tests that mutate YAML text.
DISK_YAML = textwrap.dedent("""\
    name: disk
    description: polar disk
    inputs: [u1, u2]
    params:
      radius: [0.5, 2]
    let:
      - r: radius*sqrt(u1)
      - phi: 2*pi*u2
    output:
      - x: r*cos(phi)
      - y: r*sin(phi)
    measure: lebesgue
    pdf: 1/(pi*radius**2)
    support:
      domain: box
      box: {x: [-radius, radius], y: [-radius, radius]}
      where: ["x**2 + y**2 < radius**2"]
    """)
