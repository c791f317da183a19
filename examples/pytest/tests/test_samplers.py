"""A user's own tests: assert_sampler raises AssertionError with isval's report."""
from pathlib import Path

import pytest

from isval_sym.testing import assert_sampler

HERE = Path(__file__).resolve().parent.parent
SPEC = str(HERE / "specs" / "uniform_disk_polar.yaml")
FOLD = str(HERE.parent.parent / "tests" / "impls" / "folds" / "quadrant_sign.py")   # reused from the repo


def test_polar_disk_python():
    assert_sampler(SPEC, py=str(HERE / "impls" / "disk_polar.py"), points=4096)


def test_quadrant_sign_bug_is_caught():
    with pytest.raises(AssertionError, match="coverage: FAILED"):
        assert_sampler(SPEC, py=FOLD, points=4096)
