"""The one error type for bad input: it always names the file and the field."""
from __future__ import annotations


class SpecError(Exception):
    """Bad input.  ``str(err)`` is one line: ``file: field: message``.

    The CLI prints it and exits with status 2; nothing else catches it.
    """

    def __init__(self, file: str, field: str, message: str) -> None:
        self.file = file
        self.field = field
        self.message = " ".join(str(message).split())
        super().__init__(f"{file}: {field}: {self.message}")
