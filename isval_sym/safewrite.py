"""Write files under an output directory without following links out of it.

Each file is written to a fresh temporary in its final directory (``O_CREAT | O_EXCL |
O_NOFOLLOW``), then renamed over the target: a rename replaces a symbolic link instead of
writing through it, and a reader never sees a half-written file.  Existing symbolic links
below the output directory (files or directories) are refused, as are an output path that
is not a directory and every OS error: each is a :class:`SpecError` naming the path and
``field`` (the command-line option), so the CLI prints one line and exits 2.
"""
from __future__ import annotations

import os
from typing import Mapping

from .errors import SpecError


def _fail(path: str, field: str, why: str) -> SpecError:
    return SpecError(path, field, why)


def _os_reason(err: OSError) -> str:
    return err.strerror or type(err).__name__


def _mkdir(d: str, field: str) -> None:
    try:
        os.makedirs(d)
    except OSError as err:
        raise _fail(d, field, f"cannot create directory: {_os_reason(err)}") from None


def _ensure_dir(outdir: str, parts: list[str], field: str, create: bool = True) -> str:
    """``outdir/parts...`` as an existing directory, created as needed (only checked if
    not ``create``); ``outdir`` itself may be a link to a directory (the user named it),
    nothing below it may."""
    d = outdir
    for i, part in enumerate([""] + parts):
        d = os.path.join(d, part) if i else d
        if i and os.path.islink(d):
            raise _fail(d, field, "is a symbolic link; refusing to write through it")
        if os.path.lexists(d) and not os.path.isdir(d):
            raise _fail(d, field, "exists and is not a directory")
        if not os.path.lexists(d):
            if not create:
                return d
            _mkdir(d, field)
    return d


def _check_target(path: str, field: str) -> None:
    if os.path.islink(path):
        raise _fail(path, field, "is a symbolic link; refusing to write through it")
    if os.path.lexists(path) and not os.path.isfile(path):
        raise _fail(path, field, "exists and is not a regular file")


def write_file(directory: str, name: str, data: bytes, field: str) -> str:
    """Replace ``directory/name`` (a real directory) by ``data`` atomically; return its path."""
    path = os.path.join(directory, name)
    _check_target(path, field)
    tmp = os.path.join(directory, f".{name}.{os.getpid()}.tmp")
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(tmp, flags, 0o666)
    except OSError as err:
        raise _fail(path, field, f"cannot write: {_os_reason(err)}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except OSError as err:
        if os.path.lexists(tmp):
            os.unlink(tmp)
        raise _fail(path, field, f"cannot write: {_os_reason(err)}") from None
    return path


def write_tree(outdir: str, files: Mapping[str, bytes], field: str) -> list[str]:
    """Write ``{relative/path: data}`` under ``outdir``; returns the paths, sorted.  Every
    path is checked before the first file is written, so a refused link writes nothing."""
    for rel in sorted(files):
        *parts, name = rel.split("/")
        _check_target(os.path.join(_ensure_dir(outdir, parts, field, create=False), name), field)
    written = []
    for rel in sorted(files):
        *parts, name = rel.split("/")
        d = _ensure_dir(outdir, parts, field)
        written.append(write_file(d, name, files[rel], field))
    return written
