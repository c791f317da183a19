"""On-disk cache of the reference side of ``check-impl`` (numpy arrays only, never pickles).

An entry is one ``impl.Reference`` (Sobol points, edge probes and the spec's T at both) or
one ``impl_normalisation.Prepared`` (the normalisation check's reference samples, their
p_in/pdf_ref and the support points outside the image), stored as an ``.npz`` file named
by the SHA-256 of its key: the kind and its version, the spec's hash
(``certificate.spec_hash``), the point count, seed and precision (and the normalisation
check's fixed options), and the isval, sympy, numpy and Python versions.  Arrays are read with ``allow_pickle=False``, so a
cache file can hold data but never code.  A file that is missing, unreadable, truncated
or of the wrong shape is a miss (the reference is recomputed and the entry rewritten);
writes go to a temporary file in the same directory and are renamed into place
(atomic on POSIX), so a concurrent reader sees either the old entry or the new one.

Compiled C libraries (``compile``) are kept too, under ``lib/``, as ccache's direct mode
does: the entry is named by the compiler's identity (resolved path, size, mtime,
``--version``), its flags, the include-path environment, the driver's source, the user's
file's path and ``isolate``'s source (which builds the command line); it is used only when
every file the compilation read (the user's file and each header, listed by ``cc -M`` when
it was built) still has the SHA-256 it had then.  A library is code: it is only ever loaded by the isolated worker, exactly as a
freshly compiled one; a compile error is never cached (it is compiled, and reported, again).

Directory: ``$ISVAL_CACHE_DIR``, else ``~/.cache/isval_sym``.  Size: at most
``$ISVAL_CACHE_MAX_MB`` MiB (default :data:`MAX_MB`); after each write the least recently
used entries (a hit refreshes an entry's mtime) are removed until the cache is at 90 % of it.
"""
from __future__ import annotations

import hashlib
import inspect
import json
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Callable, Optional, Sequence, TypeVar

import numpy as np
import sympy as sp

from . import __version__
from .certificate import spec_hash
from . import impl_normalisation
from .impl import Reference, normalisation_reference, reference
from .impl_normalisation import Prepared
from . import isolate
from .isolate import compile_c, render_driver
from .model import Spec

FORMAT = 1
Entry = TypeVar("Entry", Reference, Prepared)
MAX_MB = 1024
"""Default bound of the cache's size (``$ISVAL_CACHE_MAX_MB`` overrides): a reference entry
is 1–10 MB per spec and precision, so a library of about a hundred specs fits."""


def max_bytes() -> int:
    """The cache's size bound in bytes (``$ISVAL_CACHE_MAX_MB``, else :data:`MAX_MB`)."""
    try:
        mb = float(os.environ.get("ISVAL_CACHE_MAX_MB", MAX_MB))
    except ValueError:
        mb = MAX_MB
    return int(max(mb, 0.0) * 2 ** 20)


def _entries(directory: str) -> list[tuple[float, int, str]]:
    """(mtime, bytes, path) of every entry: a reference .npz file or a library directory."""
    out = []
    for sub in ("reference", "lib"):
        root = os.path.join(directory, sub)
        for d, dirs, files in os.walk(root):
            if sub == "lib" and os.path.isfile(os.path.join(d, "deps.json")):
                dirs[:] = []
                try:
                    size = sum(os.path.getsize(os.path.join(d, f)) for f in os.listdir(d))
                    out.append((os.path.getmtime(d), size, d))
                except OSError:
                    pass
                continue
            for f in files:
                if f.endswith(".npz") and not f.startswith(".tmp-"):
                    p = os.path.join(d, f)
                    try:
                        st = os.stat(p)
                        out.append((st.st_mtime, st.st_size, p))
                    except OSError:
                        pass
    return out


def trim(directory: str, limit: int) -> int:
    """Remove the least recently used entries until the cache holds at most 90 % of
    ``limit`` bytes (nothing when it is within ``limit``); the number removed."""
    entries = _entries(directory)
    total = sum(b for _, b, _ in entries)
    if total <= limit:
        return 0
    removed = 0
    for _, size, path in sorted(entries):
        if total <= 0.9 * limit:
            break
        if os.path.isdir(path):
            shutil.rmtree(path, ignore_errors=True)
        else:
            try:
                os.unlink(path)
            except OSError:
                continue
        total -= size
        removed += 1
    return removed


def default_dir() -> str:
    """``$ISVAL_CACHE_DIR`` or ``~/.cache/isval_sym``."""
    return os.environ.get("ISVAL_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "isval_sym")


def key(spec: Spec, points: int, seed: int, precision: str, kind: str = "reference") -> str:
    """The hex digest naming the cache entry of this reference (``kind``: ``reference`` for an
    ``impl.Reference``, ``normalisation`` for an ``impl_normalisation.Prepared``)."""
    doc = {"format": FORMAT, "spec_hash": _spec_hash(spec), "points": points, "seed": seed,
           "precision": precision, "reference": Reference.VERSION, "isval": __version__, "sympy": sp.__version__,
           "numpy": np.__version__, "python": platform.python_version()}
    if kind != "reference":
        defaults = {k: v.default for k, v in inspect.signature(impl_normalisation.prepare).parameters.items()
                    if k in ("image_points", "stray_points", "replicates", "param_sets")}
        doc.update(kind=kind, normalisation=Prepared.VERSION, **defaults)   # the options it is prepared with
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


_HASHES: dict[int, tuple[Spec, str]] = {}


def _spec_hash(spec: Spec) -> str:
    """``certificate.spec_hash(spec)``, once per spec object (it canonicalises every
    expression: ~10 ms; a batch asks twice per entry).  The memo holds the spec, so its id
    is not reused."""
    got = _HASHES.get(id(spec))
    if got is None or got[0] is not spec:
        got = (spec, spec_hash(spec))
        _HASHES[id(spec)] = got
    return got[1]


class ReferenceCache:
    """``get_or_compute(spec, points, seed, precision) -> Reference``; counts hits and misses."""

    def __init__(self, directory: Optional[str] = None) -> None:
        self.directory = directory or default_dir()
        self.hits = self.misses = self.corrupt = 0
        self.lib_hits = self.lib_misses = 0

    def path(self, digest: str) -> str:
        return os.path.join(self.directory, "reference", digest[:2], digest + ".npz")

    def load(self, digest: str) -> Optional[Reference]:
        """The stored reference, or None (absent or unusable: counted in ``corrupt``)."""
        def make(z) -> Reference:
            ref = Reference(**{f: np.array(z[f], dtype=float) for f in Reference.FIELDS})
            if not (ref.u.ndim == ref.P.ndim == ref.x_ref.ndim == 2 and len(ref.u) == len(ref.P) == len(ref.x_ref)
                    and len(ref.eu) == len(ref.eP) == len(ref.ex_ref)):
                raise ValueError("inconsistent shapes")
            return ref
        return self._load(digest, make)

    def load_normalisation(self, digest: str) -> Optional[Prepared]:
        """The stored normalisation reference, or None (absent or unusable: ``corrupt``)."""
        def make(z) -> Prepared:
            a = {f: np.array(z[f]) for f in Prepared.FIELDS}
            kinds = {"img_use": "b", "img_counts": "i", "stray_at": "i", "sizes": "i"}
            for f in Prepared.FIELDS:
                if a[f].dtype.kind != kinds.get(f, "f"):
                    raise ValueError(f"{f}: wrong dtype")
            p = Prepared(**a)
            R, N, _ = (int(v) for v in p.sizes)
            S = len(p.params)
            if not (p.params.ndim == p.img_x.ndim == p.stray_x.ndim == 2 and len(p.img_x) == S * R * N
                    and p.img_coef.shape == p.img_use.shape == (S * R * N,) and p.img_counts.shape == (S, 2)
                    and p.stray_w.shape == (len(p.stray_x),) and p.stray_at.shape == (len(p.stray_x), 2)
                    and (len(p.stray_at) == 0 or (p.stray_at.min() >= 0 and p.stray_at[:, 0].max() < S
                                                  and p.stray_at[:, 1].max() < R))):
                raise ValueError("inconsistent shapes")
            return p
        return self._load(digest, make)

    def _load(self, digest: str, make):
        path = self.path(digest)
        if not os.path.exists(path):
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                got = make(z)
        except Exception:   # any unreadable entry is a miss, never an error
            self.corrupt += 1
            return None
        _touch(path)   # recently used: the last to be trimmed
        return got

    def store(self, digest: str, ref: Reference | Prepared) -> None:
        """Write atomically (temporary file + rename); a failed write leaves no entry."""
        path = self.path(digest)
        try:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".npz", dir=os.path.dirname(path))
            try:
                with os.fdopen(fd, "wb") as fh:
                    np.savez(fh, **{f: getattr(ref, f) for f in type(ref).FIELDS})
                os.replace(tmp, path)
            except BaseException:
                os.unlink(tmp)
                raise
            trim(self.directory, max_bytes())
        except OSError:
            pass   # an unwritable cache only costs time

    def get_or_compute(self, spec: Spec, points: int, seed: int, precision: str) -> Reference:
        """``impl.reference(spec, points, seed, precision)``, from disk when stored."""
        return self._get_or_compute(key(spec, points, seed, precision), self.load,
                                    lambda: reference(spec, points, seed, precision))

    def get_or_compute_normalisation(self, spec: Spec, points: int, seed: int, precision: str) -> Prepared:
        """``impl.normalisation_reference(spec, points, seed, precision)``, from disk when stored."""
        return self._get_or_compute(key(spec, points, seed, precision, kind="normalisation"),
                                    self.load_normalisation,
                                    lambda: normalisation_reference(spec, points, seed, precision))

    def _get_or_compute(self, digest: str, load: Callable[[str], Optional[Entry]],
                        compute: Callable[[], Entry]) -> Entry:
        got = load(digest)
        if got is not None:
            self.hits += 1
            return got
        self.misses += 1
        got = compute()
        self.store(digest, got)
        return got

    # -- compiled C libraries
    def compile(self, source: str, symbols: dict[str, str], use_float: bool, workdir: str,
                cflags: Sequence[str] = ()) -> str:
        """``isolate.compile_c(source, symbols, use_float, workdir, cflags)[0]``, from the cache
        when nothing it read has changed (module doc); ImplLoadError as ``compile_c``."""
        compiler = (os.environ.get("CC") or "cc").split()
        lib = str(Path(workdir) / "libimpl.so")
        entry = None
        try:
            src = str(Path(source).resolve())
            doc = {"format": FORMAT, "isval": __version__, "compiler": compiler,
                   "identity": _compiler_identity(compiler[0]), "cflags": list(cflags), "source": src,
                   "driver": render_driver(symbols, use_float), "env": {v: os.environ.get(v) for v in _COMPILER_ENV},
                   "build": _sha(isolate.__file__)}      # compile_c's own command line lives there
            digest = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
            entry = os.path.join(self.directory, "lib", digest[:2], digest)
            if _still_valid(entry):
                shutil.copyfile(os.path.join(entry, "libimpl.so"), lib)
                _touch(entry)
                self.lib_hits += 1
                return lib
        except (OSError, ValueError, KeyError, TypeError, subprocess.SubprocessError):
            entry = None
        self.lib_misses += 1
        lib = compile_c(source, symbols, use_float, workdir, cflags)[0]
        if entry is not None:
            try:
                deps = _dependencies(compiler, source, Path(workdir) / "isval_driver.c", cflags, workdir)
                if deps is not None:
                    _store_lib(entry, lib, deps)
                    trim(self.directory, max_bytes())
            except (OSError, ValueError, subprocess.SubprocessError):
                pass   # not cached: only costs time
        return lib


_COMPILER_ENV = ("CPATH", "C_INCLUDE_PATH", "GCC_EXEC_PREFIX", "COMPILER_PATH", "LIBRARY_PATH", "LD_LIBRARY_PATH")
_IDENTITIES: dict[str, list] = {}


def _compiler_identity(cc: str) -> list:
    """Resolved path, size, mtime and ``--version`` of the compiler (once per process)."""
    if cc not in _IDENTITIES:
        path = shutil.which(cc)
        if path is None:
            raise ValueError(cc)
        real = os.path.realpath(path)
        st = os.stat(real)
        ver = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout
        _IDENTITIES[cc] = [real, st.st_size, st.st_mtime_ns, ver]
    return _IDENTITIES[cc]


def _sha(path: str) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _dependencies(compiler: list[str], source: str, driver: Path, cflags: Sequence[str],
                  workdir: str) -> Optional[dict[str, str]]:
    """path -> SHA-256 of every file the compilation reads but the generated driver (``cc -M``,
    as ``isolate.compile_c`` includes); None if a listed name is not a readable file."""
    src = Path(source).resolve()
    res = subprocess.run([*compiler, "-M", "-I", str(src.parent), *cflags, str(src), str(driver)],
                         capture_output=True, text=True, timeout=60, cwd=workdir)
    if res.returncode != 0:
        return None
    names = res.stdout.replace("\\\n", " ").split()
    deps: dict[str, str] = {}
    for name in names:
        if name.endswith(":"):
            continue
        path = os.path.realpath(os.path.join(workdir, name))
        if path == os.path.realpath(str(driver)):
            continue                      # its text is in the key
        if not os.path.isfile(path):
            return None                   # e.g. a name with a space: do not guess
        deps[path] = _sha(path)
    return deps if str(src) in deps else None


def _touch(path: str) -> None:
    try:
        os.utime(path)
    except OSError:
        pass


def _still_valid(entry: str) -> bool:
    """The entry exists and every file it was built from has its recorded SHA-256."""
    try:
        with open(os.path.join(entry, "deps.json")) as fh:
            deps = json.load(fh)
        if not isinstance(deps, dict) or not deps or not os.path.isfile(os.path.join(entry, "libimpl.so")):
            return False
        return all(os.path.isfile(p) and _sha(p) == h for p, h in deps.items())
    except (OSError, ValueError):
        return False


def _store_lib(entry: str, lib: str, deps: dict[str, str]) -> None:
    """Write the entry into a temporary directory and rename it into place (atomic)."""
    parent = os.path.dirname(entry)
    os.makedirs(parent, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=".tmp-", dir=parent)
    try:
        shutil.copyfile(lib, os.path.join(tmp, "libimpl.so"))
        with open(os.path.join(tmp, "deps.json"), "w") as fh:
            json.dump(deps, fh, sort_keys=True)
        if os.path.isdir(entry):
            shutil.rmtree(entry, ignore_errors=True)   # stale: its sources changed
        os.replace(tmp, entry)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
