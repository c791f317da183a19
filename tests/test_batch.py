"""Batch mode (``check-impl --manifest``) and the reference cache.

The batch must give every entry the verdict and per-check statuses of a one-at-a-time
``check_impl`` run, with and without a (warm or corrupt) cache; bad input is one line
and exit 2, and a C file that does not compile is that entry's ERROR only.
"""
from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

from isval_sym.batch import Batch, check_manifest
from isval_sym.cache import ReferenceCache
from isval_sym.cli import main
from isval_sym.impl import normalisation_reference, reference
from isval_sym.manifest import check_entry, load_manifest
from isval_sym.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent
IMPLS = ROOT / "tests" / "impls"
SPECS = ROOT / "specs"
PTS = 2 ** 12

ENTRIES = [   # a correct C, a float C, a mutant that fails as expected, a Python implementation
    {"name": "cos_c", "spec": str(SPECS / "cosine_hemisphere.yaml"), "c": str(IMPLS / "cosine_hemisphere.c")},
    {"name": "cos_c_float", "spec": str(SPECS / "cosine_hemisphere.yaml"),
     "c": str(IMPLS / "cosine_hemisphere_f.c"), "precision": "float32"},
    {"name": "sphere_pdf101", "spec": str(SPECS / "uniform_sphere.yaml"),
     "c": str(IMPLS / "mutants" / "uniform_sphere_pdf101.c"),
     "expect": {"verdict": "FAILED", "check": "pdf-vs-reference"}},
    {"name": "cos_py", "spec": str(SPECS / "cosine_hemisphere.yaml"), "py": str(IMPLS / "cosine_hemisphere.py")},
]


def write_manifest(path: Path, entries: list[dict]) -> str:
    path.write_text(json.dumps({"implementations": [dict(e, points=PTS) for e in entries]}))
    return str(path)


def outcome(report) -> tuple:
    return report.name, report.verdict, tuple((c.check, c.status) for c in report.checks)


@pytest.fixture(scope="module")
def manifest(tmp_path_factory) -> str:
    return write_manifest(tmp_path_factory.mktemp("batch") / "m.yaml", ENTRIES)


@pytest.fixture(scope="module")
def individual(manifest) -> list[tuple]:
    return [outcome(check_entry(e)) for e in load_manifest(manifest)]


def test_batch_matches_one_at_a_time(manifest, individual, tmp_path):
    reports = check_manifest(load_manifest(manifest), cache=ReferenceCache(str(tmp_path)), jobs=2)
    assert [outcome(r) for r in reports] == individual
    verdicts = {r.name: r.verdict for r in reports}
    assert verdicts == {"cos_c": "VERIFIED", "cos_c_float": "VERIFIED", "sphere_pdf101": "FAILED",
                        "cos_py": "VERIFIED"}
    assert reports[2].expect is not None


def test_warm_and_corrupt_cache_give_the_same_verdicts(manifest, individual, tmp_path):
    entries = load_manifest(manifest)
    cold = ReferenceCache(str(tmp_path))
    check_manifest(entries, cache=cold, jobs=2)
    # one reference and one normalisation reference per (spec, points, seed, precision):
    # cosine f64 (C and Python share them), f32, sphere
    assert (cold.hits, cold.misses) == (0, 6)
    warm = ReferenceCache(str(tmp_path))
    assert [outcome(r) for r in check_manifest(entries, cache=warm, jobs=2)] == individual
    assert (warm.hits, warm.misses, warm.corrupt) == (6, 0, 0)
    for f in (tmp_path / "reference").rglob("*.npz"):
        f.write_bytes(b"not an npz file")
    broken = ReferenceCache(str(tmp_path))
    assert [outcome(r) for r in check_manifest(entries, cache=broken, jobs=1)] == individual
    assert (broken.hits, broken.misses, broken.corrupt) == (0, 6, 6)


def test_cached_reference_is_exactly_the_computed_one(tmp_path):
    spec = load_spec(str(SPECS / "ggx_isotropic.yaml"))
    fresh = reference(spec, PTS, 3, "float32")
    cache = ReferenceCache(str(tmp_path))
    first = cache.get_or_compute(spec, PTS, 3, "float32")
    again = ReferenceCache(str(tmp_path)).get_or_compute(spec, PTS, 3, "float32")
    for field in fresh.FIELDS:
        a, b, c = getattr(fresh, field), getattr(first, field), getattr(again, field)
        assert np.array_equal(a, b, equal_nan=True) and np.array_equal(a, c, equal_nan=True), field
    # the key covers points, seed and precision: each is its own entry
    cache.get_or_compute(spec, PTS, 4, "float32")
    cache.get_or_compute(spec, PTS, 3, "float64")
    files = list((tmp_path / "reference").rglob("*"))
    assert len([f for f in files if f.suffix == ".npz"]) == 3
    assert not [f for f in files if f.name.startswith(".tmp-")]   # atomic writes leave nothing behind


def test_cached_normalisation_reference_is_exactly_the_computed_one(tmp_path):
    spec = load_spec(str(SPECS / "ggx_isotropic.yaml"))
    fresh = normalisation_reference(spec, PTS, 3, "float32")
    first = ReferenceCache(str(tmp_path)).get_or_compute_normalisation(spec, PTS, 3, "float32")
    again = ReferenceCache(str(tmp_path))
    got = again.get_or_compute_normalisation(spec, PTS, 3, "float32")
    assert (again.hits, again.misses) == (1, 0)
    for field in fresh.FIELDS:
        a, b, c = getattr(fresh, field), getattr(first, field), getattr(got, field)
        assert a.dtype == c.dtype and np.array_equal(a, b) and np.array_equal(a, c), field
    assert len(fresh.params) == 4 and fresh.rows() > 0
    # a float64 entry is its own (the support band differs)
    ReferenceCache(str(tmp_path)).get_or_compute_normalisation(spec, PTS, 3, "float64")
    assert len(list((tmp_path / "reference").rglob("*.npz"))) == 2


def test_misshapen_normalisation_entry_is_a_miss(tmp_path):
    spec = load_spec(str(SPECS / "uniform_cone.yaml"))
    ReferenceCache(str(tmp_path)).get_or_compute_normalisation(spec, PTS, 0, "float64")
    (path,) = (tmp_path / "reference").rglob("*.npz")
    with np.load(path) as z:
        arrays = {f: z[f] for f in z.files}
    arrays["stray_at"] = arrays["stray_at"] + 99          # points at a param vector that is not there
    arrays["stray_at"] = np.vstack([arrays["stray_at"], [[99, 0]]])
    arrays["stray_x"] = np.vstack([arrays["stray_x"], np.zeros((1, 3))])
    arrays["stray_w"] = np.append(arrays["stray_w"], 1.0)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    c2 = ReferenceCache(str(tmp_path))
    got = c2.get_or_compute_normalisation(spec, PTS, 0, "float64")
    assert (c2.hits, c2.misses, c2.corrupt) == (0, 1, 1)
    assert got.stray_at.shape[0] == 0 or got.stray_at[:, 0].max() < len(got.params)
    arrays = {f: getattr(got, f) for f in got.FIELDS}
    arrays["img_use"] = arrays["img_use"].astype(float)     # a bool array stored as float: wrong dtype
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    c3 = ReferenceCache(str(tmp_path))
    c3.get_or_compute_normalisation(spec, PTS, 0, "float64")
    assert (c3.hits, c3.corrupt) == (0, 1)


def test_truncated_or_misshapen_entry_is_a_miss(tmp_path):
    spec = load_spec(str(SPECS / "cosine_hemisphere.yaml"))
    cache = ReferenceCache(str(tmp_path))
    cache.get_or_compute(spec, PTS, 0, "float64")
    (path,) = (tmp_path / "reference").rglob("*.npz")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    c2 = ReferenceCache(str(tmp_path))
    ref = c2.get_or_compute(spec, PTS, 0, "float64")
    assert (c2.hits, c2.misses, c2.corrupt) == (0, 1, 1)
    assert np.array_equal(ref.x_ref, reference(spec, PTS, 0, "float64").x_ref)
    with open(path, "wb") as fh:   # readable, but the arrays do not fit together
        np.savez(fh, **{f: np.zeros((3, 2)) if f != "x_ref" else np.zeros((5, 3)) for f in ref.FIELDS})
    c3 = ReferenceCache(str(tmp_path))
    c3.get_or_compute(spec, PTS, 0, "float64")
    assert (c3.hits, c3.corrupt) == (0, 1)
    c4 = ReferenceCache(str(tmp_path))     # the recomputed entry was written back
    c4.get_or_compute(spec, PTS, 0, "float64")
    assert (c4.hits, c4.corrupt) == (1, 0)


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["check-impl", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_manifest_uses_the_cache_unless_no_cache(tmp_path, capsys, monkeypatch):
    cache_dir = tmp_path / "cache"
    monkeypatch.setenv("ISVAL_CACHE_DIR", str(cache_dir))
    m = write_manifest(tmp_path / "m.yaml", ENTRIES[:1] + ENTRIES[2:3])
    code, out, _ = _cli(capsys, "--manifest", m, "--no-cache", "--json", "-q")
    assert code == 0                      # the mutant fails as its expect says: holds
    doc = json.loads(out)
    assert [r["verdict"] for r in doc["results"]] == ["VERIFIED", "FAILED"]
    assert doc["results"][1]["expectation_met"] is True
    assert not cache_dir.exists()
    code, out2, _ = _cli(capsys, "--manifest", m, "--json", "-q")
    assert code == 0 and len(list(cache_dir.rglob("*.npz"))) == 4      # reference + normalisation, 2 specs
    assert [r["verdict"] for r in json.loads(out2)["results"]] == ["VERIFIED", "FAILED"]


def test_unexpected_failure_exits_1(tmp_path, capsys):
    m = write_manifest(tmp_path / "m.yaml", [dict(ENTRIES[2], expect={"verdict": "FAILED", "check": "coverage"})])
    code, out, _ = _cli(capsys, "--manifest", m, "--no-cache", "-q")
    assert code == 1 and "UNEXPECTED" in out


def test_bad_manifest_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("implementations:\n  - spec: x.yaml\n    c: a.c\n    colour: red\n")
    code, out, err = _cli(capsys, "--manifest", str(bad), "--no-cache")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "bad.yaml" in err and "colour" in err and "Traceback" not in err
    code, _, err = _cli(capsys, "--manifest", str(bad), "specs/x.yaml")
    assert code == 2 and err.count("\n") == 1 and "--manifest" in err


def test_compile_error_is_that_entry_error_and_exit_2(tmp_path, capsys):
    """Decided: a C file that does not compile is bad input, so the batch exits 2 (as
    ``report.exit_code`` and single check-impl do), after checking and reporting every
    other entry; stderr has one line per ERROR entry naming the file."""
    entries = [ENTRIES[0], {"name": "broken_c", "spec": str(SPECS / "cosine_hemisphere.yaml"),
                            "c": str(IMPLS / "mutants" / "compile_error.c")}]
    m = write_manifest(tmp_path / "m.yaml", entries)
    code, out, err = _cli(capsys, "--manifest", m, "--no-cache", "--json", "-q")
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1 and "broken_c" in lines[0] and "compile_error.c" in lines[0]
    assert "Traceback" not in err
    doc = json.loads(out)
    assert [r["verdict"] for r in doc["results"]] == ["VERIFIED", "ERROR"]
    assert "compile_error.c" in doc["results"][1]["error"]


def test_spec_that_does_not_load_is_that_entry_error(tmp_path):
    bad_spec = tmp_path / "bad.yaml"
    bad_spec.write_text("name: bad\ninputs: [u1]\n")
    entries = load_manifest(write_manifest(tmp_path / "m.yaml", [
        ENTRIES[0], {"name": "bad", "spec": str(bad_spec), "c": str(IMPLS / "cosine_hemisphere.c")}]))
    batch = Batch(jobs=2)
    reports = batch.run(entries)
    assert [r.verdict for r in reports] == ["VERIFIED", "ERROR"]
    assert str(bad_spec) in reports[1].error
    assert set(batch.timings) == {"load", "compile", "check"}


def test_compiled_library_is_reused_until_a_file_it_read_changes(tmp_path):
    from isval_sym.isolate import ImplLoadError, make_workdir, open_c
    import shutil
    src_dir = tmp_path / "src"
    src_dir.mkdir()
    (src_dir / "k.h").write_text("#define K 1.0\n")
    src = src_dir / "impl.c"
    body = (IMPLS / "cosine_hemisphere.c").read_text()
    src.write_text('#include "k.h"\n' + body.replace("w[2] * INV_PI", "w[2] * K * INV_PI", 1))
    sym = {"sample": "cosine_hemisphere_sample", "pdf": "cosine_hemisphere_pdf"}
    cache = ReferenceCache(str(tmp_path / "cache"))
    work = []

    def build():
        wd = make_workdir()
        work.append(wd)
        return cache.compile(str(src), sym, False, wd)

    def pdf(lib):
        with open_c(str(src), symbols=sym, m=3, n=2, lib=lib) as iso:
            return float(iso.pdf(np.array([[0.0, 0.0, 1.0]]), np.zeros((1, 0)))[0])
    try:
        assert "K * INV_PI" in src.read_text() and pdf(build()) == pytest.approx(1 / np.pi)
        assert (cache.lib_hits, cache.lib_misses) == (0, 1)
        assert pdf(build()) == pytest.approx(1 / np.pi)
        assert (cache.lib_hits, cache.lib_misses) == (1, 1)
        (src_dir / "k.h").write_text("#define K 2.0\n")          # a header changes: rebuilt
        assert pdf(build()) == pytest.approx(2 / np.pi)
        assert (cache.lib_hits, cache.lib_misses) == (1, 2)
        src.write_text(src.read_text() + "\nint broken(void) { return }\n")   # errors are never cached
        for _ in range(2):
            with pytest.raises(ImplLoadError):
                build()
        assert cache.lib_misses == 4
        assert not [p for p in (tmp_path / "cache").rglob(".tmp-*")]
    finally:
        for wd in work:
            shutil.rmtree(wd, ignore_errors=True)


def test_batch_uses_threads_when_another_thread_runs(manifest, individual, tmp_path):
    """Forking beside a running thread could inherit a held lock: the batch falls back to
    threads and gives the same outcomes."""
    import threading
    from isval_sym import batch as batch_mod
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert not batch_mod._can_fork()
        b = Batch(cache=ReferenceCache(str(tmp_path)), jobs=2)
        assert [outcome(r) for r in b.run(load_manifest(manifest))] == individual
        assert b.timings["load"] > 0 and b.timings["compile"] > 0      # the threaded path's phases
    finally:
        stop.set()
        t.join()


def test_cache_is_trimmed_to_its_bound_least_recently_used_first(tmp_path, monkeypatch):
    """Past $ISVAL_CACHE_MAX_MB the oldest entries go (to 90 % of the bound); an entry just
    read is the most recent, so it stays; within the bound nothing is removed."""
    import os
    import time
    from isval_sym import cache as cache_mod
    d = tmp_path / "c"
    for i in range(5):   # five 1 MiB entries, oldest first
        p = d / "reference" / "ab" / f"e{i}.npz"
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"\0" * 2 ** 20)
        os.utime(p, (time.time() - 100 + i, time.time() - 100 + i))
    assert cache_mod.trim(str(d), 5 * 2 ** 20) == 0                       # within the bound
    os.utime(d / "reference" / "ab" / "e0.npz")                             # e0 used just now
    assert cache_mod.trim(str(d), int(3.5 * 2 ** 20)) == 2                  # 5 MiB -> 3 MiB <= 3.15
    left = sorted(p.name for p in (d / "reference" / "ab").iterdir())
    assert left == ["e0.npz", "e3.npz", "e4.npz"]
    monkeypatch.setenv("ISVAL_CACHE_MAX_MB", "0.5")
    assert cache_mod.max_bytes() == 2 ** 19
    spec = load_spec("specs/uniform_disk_polar.yaml")
    ReferenceCache(str(d)).get_or_compute(spec, 1024, 0, "float64")        # a write trims
    assert sum(f.stat().st_size for f in d.rglob("*") if f.is_file()) <= 2 ** 19


# ----------------------------------------------------------------------------- fork server

HOSTILE = IMPLS / "hostile"


def _mapped_files(pid: int) -> set[str]:
    return {ln.split(None, 5)[5].strip() for ln in Path(f"/proc/{pid}/maps").read_text().splitlines()
            if len(ln.split(None, 5)) == 6}


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="reads /proc")
def test_fork_server_survives_crash_and_hang_which_are_failed_at_the_point(tmp_path, monkeypatch):
    """Under the fork server a crashing and a hanging sampler are FAILED naming the point, the
    next entries still run (on the same server, alive throughout), and the server never has
    the user's code: no file from the temp dir mapped, no user module imported by it."""
    import tempfile

    import isval_sym.batch as batch_mod

    monkeypatch.setenv("ISVAL_HOSTILE_PIDS", str(tmp_path / "pids"))
    record = tmp_path / "imported"
    monkeypatch.setenv("ISVAL_TEST_IMPORTED", str(record))
    user = recording_impl(tmp_path)
    cos = str(SPECS / "cosine_hemisphere.yaml")
    hostile = {"spec": cos, "c": str(HOSTILE / "hostile.c"), "pdf": "hostile_pdf"}
    entries = [dict(hostile, name="crash", sample="forkcrash_sample"),
               dict(hostile, name="hang", sample="hang_sample", timeout=3),
               {"name": "py_user", "spec": cos, "py": str(user)},
               dict(hostile, name="py_crash", c=None, py=str(HOSTILE / "hostile.py"), sample="forkcrash_sample"),
               {"name": "ok_c", "spec": cos, "c": str(IMPLS / "cosine_hemisphere.c")},
               {"name": "py_user_again", "spec": cos, "py": str(user)}]
    entries = [{k: v for k, v in e.items() if v is not None} for e in entries]
    servers, seen = [], []
    real = batch_mod.forking

    @contextlib.contextmanager
    def watched():
        with real() as fs:
            servers.append(fs)
            yield fs

    def progress(done, total, rep):
        fs = servers[-1]
        seen.append((rep.name, fs.proc.poll(), _mapped_files(fs.proc.pid)))

    monkeypatch.setattr(batch_mod, "forking", watched)
    reports = check_manifest(load_manifest(write_manifest(tmp_path / "m.yaml", entries)), jobs=1,
                             progress=progress)
    by = {r.name: r for r in reports}
    crash = next(c for c in by["crash"].checks if c.status == "FAILED")
    assert by["crash"].verdict == "FAILED" and crash.evidence["user_error"] == "crash"
    assert "SIGSEGV" in crash.message and crash.where["crash_point"]["u"][0] > 0.99
    hang = next(c for c in by["hang"].checks if c.status == "FAILED")
    assert by["hang"].verdict == "FAILED" and hang.evidence["user_error"] == "timeout"
    assert "did not return within 3 s" in hang.message and " at point " in hang.message
    py_crash = next(c for c in by["py_crash"].checks if c.status == "FAILED")
    assert py_crash.evidence["user_error"] == "crash" and "SIGSEGV" in py_crash.message
    assert [by[n].verdict for n in ("ok_c", "py_user", "py_user_again")] == ["VERIFIED"] * 3
    (fs,) = servers
    assert fs.broken is None and fs.spawned >= len(entries) and fs.proc.returncode == 0
    assert [s[1] for s in seen] == [None] * len(entries)          # the server outlived every entry
    # user code lives in the workers' temp dirs, the test's dir, the compiled-library cache and
    # the hostile sources; the server maps only the interpreter and its packages (which may well
    # live under the temp dir too, as a CI clone in /tmp does: so not every /tmp path is suspect)
    from isval_sym import cache
    user_places = (os.path.join(tempfile.gettempdir(), "isval_impl_"), str(tmp_path), cache.default_dir())
    assert not any(p.startswith(user_places) or "hostile" in p or "isval_impl_" in p for s in seen for p in s[2])
    importers = [int(ln.split()[0]) for ln in record.read_text().splitlines()]
    assert len(importers) == 2 and len(set(importers)) == 2 and fs.proc.pid not in importers


def test_forked_checking_processes_fork_their_workers_from_a_fork_server(tmp_path, monkeypatch):
    """jobs=2 over two spec files (two checking processes): every worker is forked by a fork
    server (its supervisor's parent), none is started, and the verdicts are those alone."""
    record = tmp_path / "imported"
    monkeypatch.setenv("ISVAL_TEST_IMPORTED", str(record))
    user = recording_impl(tmp_path)
    other = tmp_path / "cosine_hemisphere_copy.yaml"
    other.write_text((SPECS / "cosine_hemisphere.yaml").read_text())
    entries = [{"name": f"{k}{i}", "spec": spec, "py": str(user)}
               for k, spec in (("a", str(SPECS / "cosine_hemisphere.yaml")), ("b", str(other))) for i in range(2)]
    reports = check_manifest(load_manifest(write_manifest(tmp_path / "m.yaml", entries)), jobs=2)
    assert [r.verdict for r in reports] == ["VERIFIED"] * 4
    lines = record.read_text().splitlines()
    assert len(lines) == 4 and all(ln.split()[1] == "forked" for ln in lines), lines


def recording_impl(tmp_path: Path) -> Path:
    """The correct Python cosine_hemisphere sampler, which appends to $ISVAL_TEST_IMPORTED at
    import its pid and how its worker came to be: "forked" if its supervisor's parent is a
    fork server, else "started"."""
    user = tmp_path / "recording.py"
    user.write_text(
        "import os\n"
        "_stat = open(f'/proc/{os.getppid()}/stat').read()\n"
        "_grand = int(_stat[_stat.rfind(')') + 2:].split()[1])\n"
        "_how = 'forked' if b'zygote' in open(f'/proc/{_grand}/cmdline', 'rb').read() else 'started'\n"
        "with open(os.environ['ISVAL_TEST_IMPORTED'], 'a') as f:\n"
        "    f.write(f'{os.getpid()} {_how}\\n')\n"
        f"exec(open({str(IMPLS / 'cosine_hemisphere.py')!r}).read())\n")
    return user


def test_batch_without_fork_server_gives_the_same_verdicts(manifest, individual, tmp_path):
    reports = check_manifest(load_manifest(manifest), jobs=2, fork_server=False)
    assert [outcome(r) for r in reports] == individual
