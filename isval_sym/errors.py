"""The one error type for bad input: it always names the file and the field.

``printable(text)`` escapes what a terminal would act on (newlines, CR, other
control characters, lone surrogates from undecodable file names, bidi
controls), so a hostile file name or key cannot forge or hide output lines.
"""
from __future__ import annotations


def printable(text: object) -> str:
    r"""``text`` with every non-printable character escaped (``\n``, ``\x1b``, ``\udcff``); space is kept."""
    s = str(text)
    if s.isprintable():
        return s
    return "".join(ch if ch.isprintable() else ch.encode("unicode_escape", "backslashreplace").decode("ascii")
                   for ch in s)


class SpecError(Exception):
    """Bad input.  ``str(err)`` is one line: ``file: field: message``.

    The CLI prints it and exits with status 2; nothing else catches it.  All three
    parts are passed through :func:`printable`; whitespace runs in the message collapse.
    """

    def __init__(self, file: str, field: str, message: str) -> None:
        self.file = file
        self.field = field
        self.message = printable(" ".join(str(message).split()))
        super().__init__(f"{printable(file)}: {printable(field)}: {self.message}")
