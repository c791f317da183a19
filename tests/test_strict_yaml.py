"""strict_yaml: repeated keys, merge keys and anchors refused, for specs and manifests alike,
as one-line errors naming the file (exit 2 through the CLI); manifest int fields stay ints."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

import cli_each
from isval_sym import strict_yaml
from isval_sym.errors import SpecError
from isval_sym.manifest import load_manifest
from isval_sym.spec import _StrictLoader

ROOT = Path(__file__).resolve().parents[1]
SPEC = str(ROOT / "specs" / "cosine_hemisphere.yaml")
C_IMPL = str(ROOT / "tests" / "impls" / "cosine_hemisphere.c")


def _manifest(tmp_path: Path, body: str) -> str:
    p = tmp_path / "m.yaml"
    p.write_text(body)
    return str(p)


def _entry(extra: str = "") -> str:
    return f"implementations:\n  - spec: {SPEC}\n    c: {C_IMPL}\n{extra}"


def test_spec_loader_is_the_shared_one():
    assert _StrictLoader is strict_yaml.NumberTextLoader
    assert issubclass(strict_yaml.NumberTextLoader, strict_yaml.StrictLoader)


def test_types_kept_or_text():
    text = "a: 10\nb: 0.1\nc: [1, 2.5]\nd: text\n"
    assert strict_yaml.load(text, "x.yaml") == {"a": 10, "b": 0.1, "c": [1, 2.5], "d": "text"}
    assert strict_yaml.load(text, "x.yaml", strict_yaml.NumberTextLoader) == \
        {"a": "10", "b": "0.1", "c": ["1", "2.5"], "d": "text"}


@pytest.mark.parametrize("text, key", [
    ("a: 1\na: 2\n", "a"),
    ("top:\n  x: 1\n  x: 1\n", "x"),                  # nested, same value
    ("l:\n  - {p: 1, p: 2}\n", "p"),                 # flow map in a list
    ('"q": 1\nq: 2\n', "q"),                          # quoted and plain are one key
])
@pytest.mark.parametrize("loader", [strict_yaml.StrictLoader, strict_yaml.NumberTextLoader])
def test_repeated_key_is_refused(text, key, loader):
    with pytest.raises(SpecError) as info:
        strict_yaml.load(text, "d.yaml", loader)
    msg = str(info.value)
    assert msg.startswith("d.yaml: yaml: line ") and f"duplicate key '{key}'" in msg and "\n" not in msg


def test_merge_key_and_anchors_are_refused():
    with pytest.raises(SpecError, match="merge keys"):
        strict_yaml.load("a: 1\n<<: {b: 2}\n", "m.yaml")
    with pytest.raises(SpecError, match="anchors and aliases are not allowed"):
        strict_yaml.load("base: &b {x: 1}\nother: *b\n", "m.yaml")


def test_syntax_error_is_one_line_with_position():
    with pytest.raises(SpecError) as info:
        strict_yaml.load("a: [1, 2\n", "s.yaml")
    msg = str(info.value)
    assert msg.startswith("s.yaml: yaml: line ") and "column" in msg and "\n" not in msg


# ----------------------------------------------------------------------------- manifests

def test_manifest_int_fields_still_load(tmp_path):
    (e,) = load_manifest(_manifest(tmp_path, _entry("    points: 4096\n    seed: 3\n    timeout: 12\n")))
    assert e.points == 4096 and isinstance(e.points, int) and e.seed == 3 and e.timeout == 12.0


@pytest.mark.parametrize("extra, key", [
    ("    points: 4096\n    points: 64\n", "points"),      # the one that silently won before
    ("    c: other.c\n", "c"),
])
def test_manifest_repeated_field_is_refused(tmp_path, extra, key):
    path = _manifest(tmp_path, _entry(extra))
    with pytest.raises(SpecError) as info:
        load_manifest(path)
    assert str(info.value).startswith(f"{path}: yaml: line ") and f"duplicate key '{key}'" in str(info.value)


def test_manifest_repeated_top_level_and_merge_are_refused(tmp_path):
    with pytest.raises(SpecError, match="duplicate key 'implementations'"):
        load_manifest(_manifest(tmp_path, _entry() + _entry()))
    with pytest.raises(SpecError, match="merge keys"):
        load_manifest(_manifest(tmp_path, _entry("    <<: {points: 64}\n")))


def test_manifest_not_utf8_is_one_line(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_bytes(b"implementations: \xff\n")
    with pytest.raises(SpecError, match="not UTF-8"):
        load_manifest(str(p))


def test_cli_repeated_manifest_key_is_exit_2_one_line(tmp_path):
    path = _manifest(tmp_path, _entry("    points: 4096\n    points: 64\n"))
    proc = cli_each.isval("check-impl", "--manifest", path, "--no-cache", timeout=120, cwd=ROOT,
                          env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "duplicate key 'points'" in lines[0] and "m.yaml" in lines[0]
    assert "Traceback" not in proc.stderr
