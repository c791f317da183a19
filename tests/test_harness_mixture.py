"""The C harness's mixture mode (isval_check_mixture.h) on the generated one-sample MIS sampler."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from isval_sym.harness import write_harness

ROOT = Path(__file__).resolve().parents[1]
GCC = shutil.which("gcc")


@pytest.mark.skipif(GCC is None, reason="gcc is required")
def test_mixture_mode_passes_correct_and_names_the_failing_branch(tmp_path: Path) -> None:
    hdr = write_harness(str(tmp_path / "h"))
    assert (Path(hdr).parent / "isval_check_mixture.h").is_file()
    exe = tmp_path / "mix"
    subprocess.run([GCC, "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O1",
                    f"-I{Path(hdr).parent}", f"-I{ROOT / 'generated' / 'c' / 'mixtures'}",
                    str(ROOT / "tests" / "harness_c" / "mixture_check.c"), "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True, timeout=120)
    out = dict(line.split(" ", 1) for line in
               subprocess.run([str(exe)], check=True, capture_output=True, text=True, timeout=60).stdout.splitlines())
    assert out["correct"].startswith("PASS") and out["correct-float"].startswith("PASS")
    assert out["correct-pdf"] == "0 -1" and out["correct-float-pdf"] == "0 -1"
    # edge probes of each branch (t, u2 in {0, 1/8, ..., 7/8, U_HI}, 32 probes) with the spec's T as the
    # reference and its support S^2 where z > 0: no failure, no warning, in double and float
    assert out["correct-edges"] == "| 32 0 0 0 | 32 0 0 0" and out["correct-float-edges"] == "| 32 0 0 0 | 32 0 0 0"
    assert out["correct-model"] == "ok" and out["correct-float-model"] == "ok"
    assert out["correct-whole-edges"] == "PASS 32 0" and out["correct-float-whole-edges"] == "PASS 32 0"
    # NaN at u1 = 0: the cosine branch (t = 0) and the whole sampler's edge probes name the point
    assert out["nan-at-zero"] == "FAIL | mis [branch 1 (cosine)]: FAIL | mis [branch 2 (uniform)]: PASS"
    assert out["nan-at-zero-message"] == "9 of 32 edge probes fail (first: nonfinite_sample at u=(0, 0))"
    assert out["nan-at-zero-whole"] == "9 of 32 edge probes fail (first: nonfinite_sample at u=(0, 0))"
    # the cosine branch reusing the selector without rescaling: branch 1 fails, branch 2 passes
    assert out["raw"] == "FAIL | mis [branch 1 (cosine)]: FAIL | mis [branch 2 (uniform)]: PASS"
    # the cosine lobe's pdf alone: every point differs from Σ q_i, and branch 1 is named
    assert out["lone-pdf"] == "4096 0"
