"""pytest plugin: specs and implementation manifests as test items.

Registered under the ``pytest11`` entry point, so it is loaded by every pytest run once
isval_sym is installed; it stays inert (no import beyond this module, no collection)
unless ``--isval`` is given or the project's pyproject.toml has a ``[tool.isval]`` table::

    [tool.isval]
    specs = ["specs"]                 # spec files or directories
    manifest = "isval-manifest.yaml"  # or a list; see isval_sym.manifest
    timeout = 8                       # symbolic budget per spec, seconds

``pytest --isval specs/`` collects each spec as one item (``prove``), each manifest entry
as one item (``check_impl`` through the session's shared ``batch.Batch``, so entries of
one spec load, compile and compute its reference once).  An item passes when the report holds (``testing.holds``:
PROVED/VERIFIED, or failing exactly as its ``expect`` says); a failure shows the CLI's
report text with the localisation.  Each check's status is a report section and a
``user_properties`` entry (so ``--junitxml`` records it).  Items carry only paths and
options, so they are rebuilt from the node id on every xdist worker.
"""
from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any, Optional

import pytest

CONFIG_KEYS = ("specs", "manifest", "timeout")
_settings_key = pytest.StashKey["Optional[_Settings]"]()
_batch_key = pytest.StashKey[Any]()


class _Settings:
    """What --isval / [tool.isval] asked for (immutable after configure)."""

    def __init__(self, roots: list[Path], manifests: list[Path], timeout: Optional[float],
                 points: Optional[int], html: Optional[Path]) -> None:
        self.roots = roots
        self.manifests = manifests
        self.timeout = timeout
        self.points = points
        self.html = html

    def wants(self, path: Path) -> bool:
        path = path.resolve()
        return path in self.manifests or any(path == r or r in path.parents for r in self.roots)


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("isval", "isval_sym: specs and implementations as tests")
    group.addoption("--isval", action="store_true", default=False,
                    help="collect isval specs (*.yaml under the given paths) and manifests as tests")
    group.addoption("--isval-manifest", action="append", default=[], metavar="FILE",
                    help="implementation manifest to collect (repeatable; implies --isval)")
    group.addoption("--isval-timeout", type=float, default=None, metavar="SECONDS",
                    help="symbolic budget per spec (default: [tool.isval] timeout, else isval's 8 s)")
    group.addoption("--isval-points", type=int, default=None, metavar="N",
                    help="QMC points per check (default: isval's)")
    group.addoption("--isval-html", default=None, metavar="DIR",
                    help="write each item's HTML report to DIR/<node id>/index.html")
    group.addoption("--isval-no-cache", action="store_true", default=False,
                    help="do not read or write the reference cache ($ISVAL_CACHE_DIR, default ~/.cache/isval_sym)")


def _tool_table(config: pytest.Config) -> Optional[dict[str, Any]]:
    path = config.rootpath / "pyproject.toml"
    if not path.is_file():
        return None
    try:
        import tomllib
    except ImportError:  # Python 3.10
        try:
            import tomli as tomllib  # type: ignore[no-redef]
        except ImportError:
            return None
    with open(path, "rb") as fh:
        try:
            table = tomllib.load(fh).get("tool", {}).get("isval")
        except tomllib.TOMLDecodeError as err:
            raise pytest.UsageError(f"{path}: {err}") from None
    if table is None:
        return None
    for key in table:
        if key not in CONFIG_KEYS:
            raise pytest.UsageError(f"{path}: tool.isval.{key}: unknown field (known: {', '.join(CONFIG_KEYS)})")
    return table


def _paths(config: pytest.Config, value: Any, field: str) -> list[Path]:
    if value is None:
        return []
    items = [value] if isinstance(value, str) else value
    if not isinstance(items, list) or not all(isinstance(v, str) for v in items):
        raise pytest.UsageError(f"pyproject.toml: tool.isval.{field}: expected a path or a list of paths")
    return [(config.rootpath / v).resolve() for v in items]


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "isval: an isval spec or implementation check (isval_sym plugin)")
    table = _tool_table(config) if config.rootpath.joinpath("pyproject.toml").is_file() else None
    manifests = [Path(m).resolve() for m in config.getoption("isval_manifest")]
    if not (config.getoption("isval") or manifests or table is not None):
        config.stash[_settings_key] = None
        return
    table = table or {}
    manifests += _paths(config, table.get("manifest"), "manifest")
    specs = _paths(config, table.get("specs"), "specs")
    explicit = config.args_source == pytest.Config.ArgsSource.ARGS
    roots = specs + ([Path(a.split("::")[0]).resolve() for a in config.args] if explicit else [])
    if not explicit:       # no paths on the command line: add the configured ones to the run
        config.args[:] = list(config.args) + [str(p) for p in specs + manifests]
    elif config.getoption("isval_manifest"):
        config.args[:] = list(config.args) + [str(Path(m).resolve()) for m in config.getoption("isval_manifest")]
    timeout = config.getoption("isval_timeout")
    if timeout is None and table.get("timeout") is not None:
        timeout = float(table["timeout"])
    html = config.getoption("isval_html")
    config.stash[_settings_key] = _Settings(roots, manifests, timeout, config.getoption("isval_points"),
                                            Path(html).resolve() if html else None)


def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> Optional[pytest.Collector]:
    settings = parent.config.stash.get(_settings_key, None)
    if settings is None or file_path.suffix not in (".yaml", ".yml") or not settings.wants(file_path):
        return None
    if file_path.resolve() in settings.manifests or _looks_like_manifest(file_path):
        return ManifestFile.from_parent(parent, path=file_path)
    return SpecFile.from_parent(parent, path=file_path)


def _looks_like_manifest(path: Path) -> bool:
    """A YAML file whose top level has an ``implementations`` key (a cheap text test: specs never do)."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError:
        return False
    return any(line.startswith("implementations:") for line in text.splitlines())


class IsvalFailure(Exception):
    """A report that does not hold; carries the report for ``repr_failure``."""

    def __init__(self, report: Any) -> None:
        super().__init__(report.verdict)
        self.report = report


class _IsvalItem(pytest.Item):
    """Runs one isval report and turns it into a pass/fail with per-check sub-results."""

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.add_marker("isval")

    command = ""

    def run_report(self) -> Any:
        raise NotImplementedError

    def runtest(self) -> None:
        from .testing import holds
        report = self.run_report()
        self.user_properties.append(("isval.verdict", str(report.verdict)))
        lines = []
        for c in report.checks:
            self.user_properties.append((f"isval.check.{c.check}", str(c.status)))
            lines.append(f"{c.check}: {c.status} by {c.method}" + (f" - {c.message}" if c.message else ""))
        if report.error:
            lines.append(f"error: {report.error}")
        self.add_report_section("call", "isval checks", "\n".join(lines) or str(report.verdict))
        html = self.config.stash[_settings_key].html
        if html is not None:
            from . import __version__
            from .htmlreport import write_html
            page = write_html([report], str(html / re.sub(r"[^\w.-]+", "_", self.nodeid)),
                              version=__version__, command=self.command)
            self.user_properties.append(("isval.html", page))
        if not holds(report):
            raise IsvalFailure(report)

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException], style: Any = None) -> Any:
        if isinstance(excinfo.value, IsvalFailure):
            from .testing import failure_text
            report = excinfo.value.report
            return report.error if report.verdict == "ERROR" and report.error else failure_text(report)
        return super().repr_failure(excinfo, style=style)

    def reportinfo(self) -> tuple[Any, Optional[int], str]:
        return self.path, None, f"isval {self.name}"


class SpecItem(_IsvalItem):
    """``isval prove`` on one spec file."""

    command = "prove"

    def run_report(self) -> Any:
        from .prove import ProveOptions, prove_path
        settings = self.config.stash[_settings_key]
        kw: dict[str, Any] = {}
        if settings.timeout is not None:
            kw["timeout"] = settings.timeout
        if settings.points is not None:
            kw["points"] = settings.points
        return prove_path(str(self.path), ProveOptions(**kw))


class ImplItem(_IsvalItem):
    """``isval check-impl`` on one manifest entry."""

    command = "check-impl"

    def __init__(self, *, entry: Any, **kw: Any) -> None:
        super().__init__(**kw)
        self.entry = entry

    def run_report(self) -> Any:
        import dataclasses
        settings = self.config.stash[_settings_key]
        entry = self.entry if settings.points is None else dataclasses.replace(self.entry, points=settings.points)
        return _batch(self.config).check(entry)

    def reportinfo(self) -> tuple[Any, Optional[int], str]:
        return self.path, None, f"isval {self.name}: {os.path.basename(self.entry.c or self.entry.py)}"


def _batch(config: pytest.Config) -> Any:
    """The session's ``batch.Batch``: manifest items share loaded specs and references
    (and the disk cache), as ``isval check-impl --manifest`` does."""
    if _batch_key not in config.stash:
        from .batch import Batch
        from .cache import ReferenceCache
        config.stash[_batch_key] = Batch(cache=None if config.getoption("isval_no_cache") else ReferenceCache(),
                                         jobs=1)
    return config.stash[_batch_key]


class SpecFile(pytest.File):
    """A spec YAML file: one item (the spec is loaded when it runs, so collection stays cheap)."""

    def collect(self) -> Any:
        yield SpecItem.from_parent(self, name=self.path.stem)


class ManifestFile(pytest.File):
    """An implementation manifest: one item per entry."""

    def collect(self) -> Any:
        from .errors import SpecError
        from .manifest import load_manifest
        try:
            entries = load_manifest(str(self.path))
        except SpecError as err:
            raise self.CollectError(str(err)) from None
        for e in entries:
            yield ImplItem.from_parent(self, name=e.name, entry=e)
