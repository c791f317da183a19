"""A new support domain is one module and one registration line (tests/toy_disk.py).

The toy unit-disk domain goes through prove (symbolic normalisation in its declared
integration coordinates, coverage on its cells), gen (C and numpy) and check-impl (the
generated numpy module, and a mutant with the pdf doubled).
"""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from isval_sym import cli, domains
from isval_sym.spec import load_spec_text
from isval_sym.errors import SpecError

from toy_disk import Disk

domains.register(Disk())

SPEC = """\
name: toy_disk_polar
description: Uniform unit disk by polar inversion, on the toy disk domain.
inputs: [u1, u2]
let:
  - r: sqrt(u1)
  - phi: 2*pi*u2
output:
  - x: r*cos(phi)
  - y: r*sin(phi)
measure: lebesgue
pdf: 1/pi
support:
  domain: disk
inverse:
  u1: x**2 + y**2
  u2: where(atan2(y, x) < 0, atan2(y, x)/(2*pi) + 1, atan2(y, x)/(2*pi))
"""


@pytest.fixture(scope="module")
def spec_path(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("toy") / "toy_disk_polar.yaml"
    p.write_text(SPEC)
    return p


def _json(capsys, argv: list[str]) -> tuple[int, dict]:
    code = cli.main(argv + ["--json", "--quiet"])
    return code, json.loads(capsys.readouterr().out)


def test_layout_is_checked_by_the_registered_domain() -> None:
    with pytest.raises(SpecError, match="disk needs 2 inputs"):
        load_spec_text(SPEC.replace("measure: lebesgue", "measure: {density: 1}"), "bad.yaml")


def test_prove_holds_on_the_toy_domain(spec_path: Path, capsys) -> None:
    code, doc = _json(capsys, ["prove", str(spec_path), "--jobs", "1"])
    (rep,) = doc["results"]
    assert code == 0 and rep["verdict"] in ("PROVED", "VERIFIED"), rep
    norm = next(c for c in rep["checks"] if c["check"] == "normalisation")
    assert norm["status"] in ("PROVED", "VERIFIED")


def test_prove_fails_a_wrong_pdf_on_the_toy_domain(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "toy_disk_double.yaml"
    bad.write_text(SPEC.replace("pdf: 1/pi", "pdf: 2/pi"))
    code, doc = _json(capsys, ["prove", str(bad), "--jobs", "1"])
    (rep,) = doc["results"]
    assert code == 1 and rep["verdict"] == "FAILED"
    assert {c["check"] for c in rep["checks"] if c["status"] == "FAILED"} >= {"identity", "normalisation"}


@pytest.fixture(scope="module")
def generated(spec_path: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("gen")
    assert cli.main(["gen", str(spec_path), "-o", str(out)]) == 0
    return out


def test_gen_prints_the_domain_support_test(generated: Path) -> None:
    py = (generated / "numpy" / "toy_disk_polar.py").read_text()
    c = (generated / "c" / "toy_disk_polar.h").read_text()
    assert "unit disk x^2 + y^2 <= 1" in c and "unit disk x^2 + y^2 <= 1" in py   # Domain.describe
    assert "numpy.where((x_**2 + y**2 <= 1), (1/numpy.pi), 0)" in py             # Domain.condition
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc:
        src = generated / "use.c"
        src.write_text('#include "toy_disk_polar.h"\nint main(void) { double u[2] = {0.3, 0.6}, x[2];\n'
                       '  toy_disk_polar_sample(u, 0, x); return toy_disk_polar_pdf(x, 0) > 0 ? 0 : 1; }\n')
        res = subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I",
                              str(generated / "c"), str(src), "-o", str(generated / "use"), "-lm"],
                             capture_output=True, text=True)
        assert res.returncode == 0, res.stderr
        assert subprocess.run([str(generated / "use")]).returncode == 0


def test_check_impl_passes_the_generated_module_and_fails_a_mutant(spec_path: Path, generated: Path,
                                                                    tmp_path: Path, capsys) -> None:
    mod = generated / "numpy" / "toy_disk_polar.py"
    code, doc = _json(capsys, ["check-impl", str(spec_path), "--py", str(mod), "--points", "4096",
                               "--fd-points", "4096", "--normalisation-points", "4096",
                               "--coverage-points", "4096"])
    (rep,) = doc["results"]
    assert code == 0 and rep["verdict"] == "VERIFIED", [(c["check"], c["status"], c["message"]) for c in rep["checks"]]
    mutant = tmp_path / "toy_disk_mutant.py"
    mutant.write_text(mod.read_text() + "\n\n_pdf = pdf\n\n\ndef pdf(x, params=None, dtype=numpy.float64):\n"
                      "    return 2 * _pdf(x, params, dtype)\n")
    code, doc = _json(capsys, ["check-impl", str(spec_path), "--py", str(mutant), "--points", "4096",
                               "--fd-points", "4096", "--normalisation-points", "4096",
                               "--coverage-points", "4096"])
    (rep,) = doc["results"]
    assert code == 1 and rep["verdict"] == "FAILED"
    failed = {c["check"] for c in rep["checks"] if c["status"] == "FAILED"}
    assert {"pdf-vs-reference", "normalisation"} <= failed
