"""``isval gen`` on hostile descriptions, hostile names and hostile output paths.

- A description with NUL, a lone surrogate, bidi overrides, separators, ``*/`` and trigraphs:
  gen exits 0, every file is complete, the header compiles (C99 and C++11), the module
  imports, and the characters appear escaped in the comments.
- Names starting with ``isval_``, ``ISVAL_``, ``<spec name>_`` or ending like a generated
  macro: gen returns (a subprocess with a timeout, so a hang fails the test) and compiles.
- ``-o``: a symlink inside the output directory (file or directory) is refused with one
  line and exit 2, the link target is untouched and nothing is written; ``-o`` on a regular
  file, or below one (a path no one can create, root included), is one line and exit 2.
"""
from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess

import pytest
import sympy as sp
import yaml

import cli_each
import namesets
from isval_sym.spec import load_spec

GCC = shutil.which("gcc")
GXX = shutil.which("g++")
WARN = namesets.WARN


def _isval(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return cli_each.isval(*args, timeout=timeout)


def _spec(tmp_path, doc: dict, name: str = "s.yaml") -> str:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, allow_unicode=False, sort_keys=False), encoding="ascii")
    return str(path)


def _doc(name: str = "hostile", **kw) -> dict:
    doc = namesets.spec_doc(name, "u", ["a"], "x", [])
    doc.update(kw)
    return doc


def _one_error(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("isval: error: "), r.stderr
    return lines[0]


def _compiles(header: str, tmp_path) -> None:
    for cc, lang, std in ((GCC, "c", "-std=c99"), (GXX, "c++", "-std=c++11")):
        if cc is None:
            continue
        r = subprocess.run([cc, "-x", lang, std, *WARN, "-fsyntax-only", header],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr[:2000]


def _imports(path: str):
    spec = importlib.util.spec_from_file_location("gen_hostile_" + str(abs(hash(path))), path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


HOSTILE = ("nul \0 end; surrogate \ud800; bidi \u202e\u2066; sep \u2028\u2029; bell \x07 "
           "vt \x0b ff \x0c del \x7f c1 \x85; close */ open /* trigraph ??/ backslash \\\n"
           "second line \r\n third")


def test_hostile_description_is_escaped(tmp_path):
    out = tmp_path / "gen"
    r = _isval("gen", "-o", str(out), _spec(tmp_path, _doc(description=HOSTILE)))
    assert r.returncode == 0, r.stderr
    header, module = out / "c" / "hostile.h", out / "numpy" / "hostile.py"
    for p in (header, module):
        data = p.read_bytes()
        assert data.endswith(b"\n") and b"\0" not in data
        text = data.decode("utf-8")   # strict: no surrogate made it to disk
        assert "\\x00" in text and "\\ud800" in text and "\\u202e" in text and "\\u2028" in text
        assert all(ch not in text for ch in "\u202e\u2066\u2028\x07\x0b\x0c\x7f\x85")
    text = header.read_text()
    assert text.index("*/") == text.index(" */\n#ifndef") + 1   # the comment ends where it should
    _compiles(str(header), tmp_path)
    mod = _imports(str(module))
    assert mod.NAME == "hostile"


PREFIXED = dict(inp="isval_u", params=["ISVAL_PI", "pfx_a", "Isval_mod", "pfx_N_IN", "q_HAS_INVERSE",
                                       "PFX_N_PARAMS"],
                out="pfx_x", lets=["isval_erfinv", "pfx_sample", "PFX_N_OUT", "ISVAL_GEN_PFX_H"])


def test_prefixed_names_terminate_and_compile(tmp_path):
    d = PREFIXED
    doc = namesets.spec_doc("pfx", d["inp"], d["params"], d["out"], d["lets"])
    out = tmp_path / "gen"
    try:
        r = _isval("gen", "-o", str(out), _spec(tmp_path, doc), timeout=240)
    except subprocess.TimeoutExpired:
        pytest.fail("isval gen did not return on isval_/<name>_ prefixed names")
    assert r.returncode == 0, r.stderr
    header = out / "c" / "pfx.h"
    text = header.read_text()
    for bad in ("const double isval_u ", "const double ISVAL_PI ", "const double pfx_N_IN ",
                "const double PFX_N_OUT "):
        assert bad not in text
    _compiles(str(header), tmp_path)
    _imports(str(out / "numpy" / "pfx.py"))


@pytest.mark.parametrize("where", ["file", "dir"])
def test_symlink_in_output_is_refused(tmp_path, where):
    spec = _spec(tmp_path, _doc())
    out = tmp_path / "gen"
    (out / "c").mkdir(parents=True)
    victim = tmp_path / "victim"
    if where == "file":
        victim.write_text("precious\n")
        os.symlink(victim, out / "c" / "hostile.h")
    else:
        victim.mkdir()
        os.symlink(victim, out / "numpy")
    line = _one_error(_isval("gen", "-o", str(out), spec))
    assert "symbolic link" in line
    if where == "file":
        assert victim.read_text() == "precious\n"
        assert os.path.islink(out / "c" / "hostile.h")
    else:
        assert os.listdir(victim) == []
        assert not (out / "c" / "hostile.h").exists()   # refused before anything is written
    assert [f for f in os.listdir(out / "c") if f.endswith(".tmp")] == []


def test_harness_symlink_is_refused(tmp_path):
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    d = tmp_path / "h"
    d.mkdir()
    os.symlink(victim, d / "isval_check.h")
    line = _one_error(_isval("gen", "--harness", str(d)))
    assert "symbolic link" in line and victim.read_text() == "precious\n"


def test_output_replaces_files_atomically(tmp_path):
    spec = _spec(tmp_path, _doc())
    out = tmp_path / "gen"
    for _ in range(2):
        r = _isval("gen", "-o", str(out), spec)
        assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(out / "c")) == ["hostile.h"]
    assert sorted(os.listdir(out / "numpy")) == ["hostile.py"]


@pytest.mark.parametrize("check", [False, True])
def test_output_on_a_file_is_one_line(tmp_path, check):
    spec = _spec(tmp_path, _doc())
    f = tmp_path / "plain"
    f.write_text("x")
    line = _one_error(_isval("gen", "-o", str(f), *(["--check"] if check else []), spec))
    assert "not a directory" in line and "Traceback" not in line
    assert f.read_text() == "x"


def test_output_that_cannot_be_created_is_one_line(tmp_path):
    # below a regular file: no process (root included) can create it
    spec = _spec(tmp_path, _doc())
    f = tmp_path / "plain"
    f.write_text("x")
    line = _one_error(_isval("gen", "-o", str(f / "sub" / "dir"), spec))
    assert "cannot create directory" in line
    line = _one_error(_isval("gen", "--harness", str(f / "h")))
    assert "cannot create directory" in line


def test_long_formulas_are_wrapped_not_cut(tmp_path):
    params = [f"a{i}" for i in range(8)]
    lets = [f"l{i}" for i in range(40)]
    doc = namesets.spec_doc("longf", "u", params, "x", lets)
    out = tmp_path / "gen"
    r = _isval("gen", "-o", str(out), _spec(tmp_path, doc))
    assert r.returncode == 0, r.stderr
    spec = load_spec(str(tmp_path / "s.yaml"))
    formula = f"{spec.outputs[0]} = {sp.sstr(spec.transform_raw[0])}"
    assert len(formula) > 200
    for path, lead in ((out / "c" / "longf.h", " *"), (out / "numpy" / "longf.py", "#")):
        lines = path.read_text().splitlines()
        assert max(len(line) for line in lines if line.startswith(lead)) <= 100
        flat = "".join(line[len(lead):].strip() for line in lines if line.startswith(lead))
        assert formula.replace(" ", "") in flat.replace(" ", ""), path
