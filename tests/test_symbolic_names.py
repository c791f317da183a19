"""The prover's internal substitution symbols (t_<input>, s_<param>) never coincide with a
user symbol: a param named ``t_u1`` is not the symbol of u1's interval substitution
(``u1 = t/(1 + t)``), which once tied u1 to that param and "proved" a false identity."""
from __future__ import annotations

import textwrap
from pathlib import Path

from isval_sym.prove import ProveOptions, prove_path
from isval_sym.spec import load_spec
from isval_sym.symbolic.core import make_context

COLLIDING_OK = textwrap.dedent("""\
    name: tname_ok
    description: params named as the prover's internal symbols (t_u1, s_t_u1)
    inputs: [u1]
    params:
      t_u1: [0.5, 2]
      s_t_u1: [1, 3]
    output:
      - x: s_t_u1 + t_u1*u1**2
    measure: lebesgue
    pdf: 1/(2*sqrt(t_u1*(x - s_t_u1)))
    support:
      domain: box
      box: {x: [s_t_u1, s_t_u1 + t_u1]}
    """)

# pdf = 1 + x - t_u1/(1 + t_u1): the identity holds only on the curve u1 = t_u1/(1 + t_u1),
# which is exactly what the colliding substitution u1 -> t_u1/(1 + t_u1) made of u1
COLLIDING_WRONG = textwrap.dedent("""\
    name: tname_wrong
    description: a wrong pdf that the colliding substitution made look right
    inputs: [u1]
    params:
      t_u1: [0.5, 2]
    output:
      - x: u1
    measure: lebesgue
    pdf: 1 + x - t_u1/(1 + t_u1)
    support:
      domain: box
      box: {x: [0, 1]}
    """)


def _write(tmp_path: Path, text: str) -> str:
    p = tmp_path / "s.yaml"
    p.write_text(text)
    return str(p)


def test_fresh_symbols_avoid_every_user_name(tmp_path):
    spec = load_spec(_write(tmp_path, COLLIDING_OK))
    ctx = make_context(spec)
    user = {s.name for s in spec.inputs} | {p.name for p in spec.params} | {s.name for s in spec.outputs}
    fresh = {s.name for s in ctx.fresh.values()}
    assert len(fresh) == 3 and not fresh & user
    assert fresh == {"t_u1_", "s_t_u1_", "s_s_t_u1"}
    # without a clash the names are the usual ones (certificates and printed proofs unchanged)
    spec2 = load_spec(str(Path(__file__).resolve().parents[1] / "specs" / "uniform_cone.yaml"))
    assert {s.name for s in make_context(spec2).fresh.values()} == \
        {f"t_{u.name}" for u in spec2.inputs} | {f"s_{p.name}" for p in spec2.params}


def test_spec_with_a_user_symbol_named_t_u1_proves(tmp_path):
    r = prove_path(_write(tmp_path, COLLIDING_OK), ProveOptions(proofs="off"))
    checks = {c.check: c for c in r.checks}
    assert r.error is None and r.verdict in ("PROVED", "VERIFIED")
    assert checks["identity"].status == "PROVED" and checks["normalisation"].status == "PROVED"


def test_colliding_name_no_longer_proves_a_false_identity(tmp_path):
    r = prove_path(_write(tmp_path, COLLIDING_WRONG), ProveOptions(proofs="off"))
    ident = next(c for c in r.checks if c.check == "identity")
    assert r.verdict == "FAILED" and ident.status == "FAILED"
    assert "contradict the symbolic proof" not in ident.message, ident.message
