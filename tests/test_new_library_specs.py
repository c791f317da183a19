"""The GGX reflection-direction and spherical-triangle specs hold under check-impl of their
generated C references (double and float ABI), normalisation included (resolved by
importance sampling with the spec's sampler, which plain RQMC over the support is not)."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

import isval_sym

ROOT = Path(__file__).resolve().parents[1]
INC = ROOT / "generated" / "c"
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]


def _wrapper(tmp_path: Path, name: str, use_float: bool) -> Path:
    """Export the generated static inline functions under check-impl's default names."""
    t = "float" if use_float else "double"
    sfx = "_f" if use_float else ""
    src = tmp_path / f"{name}{sfx}_ref.c"
    src.write_text(textwrap.dedent(f"""\
        #define {name}_sample gen_{name}_sample
        #define {name}_pdf gen_{name}_pdf
        #define {name}_inverse gen_{name}_inverse
        #define {name}_sample_f gen_{name}_sample_f
        #define {name}_pdf_f gen_{name}_pdf_f
        #include "{name}.h"
        #undef {name}_sample
        #undef {name}_pdf
        #undef {name}_inverse
        #undef {name}_sample_f
        #undef {name}_pdf_f
        void {name}_sample(const {t} *u, const {t} *params, {t} *x);
        {t} {name}_pdf(const {t} *x, const {t} *params);
        void {name}_sample(const {t} *u, const {t} *params, {t} *x) {{ gen_{name}_sample{sfx}(u, params, x); }}
        {t} {name}_pdf(const {t} *x, const {t} *params) {{ return gen_{name}_pdf{sfx}(x, params); }}
        """))
    return src


@pytest.mark.parametrize("name", ["ggx_reflection", "spherical_triangle"])
@pytest.mark.parametrize("use_float", [False, True], ids=["double", "float"])
def test_generated_reference_holds_under_check_impl(tmp_path: Path, name: str, use_float: bool) -> None:
    src = _wrapper(tmp_path, name, use_float)
    rep = isval_sym.check_impl(str(ROOT / "specs" / f"{name}.yaml"), c=str(src), use_float=use_float,
                               cflags=["-I", str(INC), *C_FLAGS], points=2 ** 12, fd_points=2 ** 12,
                               normalisation_points=2 ** 12, coverage_points=2 ** 12)
    st = {c.check: c for c in rep.checks}
    assert rep.verdict == "VERIFIED", (rep.error, {k: (c.status, c.message) for k, c in st.items()})
    norm = st["normalisation"]
    assert norm.method.startswith("importance sampling") and norm.evidence["points"] == 2 ** 12
