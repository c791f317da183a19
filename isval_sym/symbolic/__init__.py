"""Symbolic proofs of the change-of-variables identity and its companions.

* :func:`prove_identity` — det(JᵀJ)·(w·pdf∘T)² − p_in² ≡ 0 (and |det J|·w·pdf − p_in ≡ 0
  for m == n) on (0,1)^n × params;
* :func:`prove_sign` — pdf∘T ≥ 0, w ≥ 0, p_in ≥ 0, which with the squared identity
  gives sqrt(det JᵀJ)·w·pdf = p_in;
* :func:`prove_inverse` — T⁻¹(T(u)) − u ≡ 0;
* :func:`prove_normalisation` — ∫_support pdf dμ = 1;
* :func:`explain` — J, det(JᵀJ) and the simplified product, for the report.

All use only the declared ranges and sound rewrites (see :mod:`.core`), run every
sympy call in a killed child under the caller's budget, and say PROVED only for a
literal 0 (or ratio 1); a wrong value at an exact point is FAILED with that point.

Each ``prove_*`` has a ``replay_*`` that re-executes the steps recorded by ``*_steps``
(no search; see :mod:`isval_sym.certificate`).
"""
from .explain import explain
from .identity import identity_steps, prove_identity, replay_identity
from .inverse import inverse_steps, prove_inverse, replay_inverse
from .normalisation import normalisation_steps, prove_normalisation, replay_normalisation
from .sign import prove_sign, replay_sign, sign_steps

__all__ = ["prove_identity", "prove_sign", "prove_inverse", "prove_normalisation", "explain",
           "identity_steps", "sign_steps", "normalisation_steps", "inverse_steps",
           "replay_identity", "replay_sign", "replay_normalisation", "replay_inverse"]
