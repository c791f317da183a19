"""Progress on stderr: a bar on a terminal, the plain lines elsewhere, nothing when asked."""
from __future__ import annotations

import io

from isval_sym.progress import Progress


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_terminal_gets_a_bar_redrawn_in_place() -> None:
    out = Terminal()
    bar = Progress.on(out, 4, quiet=False)
    bar.step(1, "[1/4] a.yaml: PROVED (1.0s)")
    bar.step(4, "[4/4] d.yaml: FAILED (2.0s)")
    bar.close()
    text = out.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and text.count("\n") == 1
    assert "[######" in text and "4/4" in text and "d.yaml: FAILED" in text


def test_pipe_gets_plain_lines_and_json_on_a_terminal_or_quiet_gets_nothing() -> None:
    pipe = io.StringIO()
    p = Progress.on(pipe, 2, quiet=False, as_json=True)
    p.step(1, "[1/2] a.yaml: PROVED (1.0s)")
    p.close()
    assert pipe.getvalue() == "[1/2] a.yaml: PROVED (1.0s)\n"     # unchanged non-terminal behaviour
    for stream, kw in ((Terminal(), {"quiet": False, "as_json": True}), (Terminal(), {"quiet": True}),
                       (io.StringIO(), {"quiet": True})):
        p = Progress.on(stream, 2, **kw)
        p.step(1, "x")
        p.close()
        assert stream.getvalue() == ""


def test_bar_fill_is_proportional_and_clipped() -> None:
    p = Progress(io.StringIO(), 4, "bar")
    assert p.bar(2, "x").startswith("[" + "#" * 12 + "." * 12 + "] 2/4")
    assert p.bar(9, "x").startswith("[" + "#" * 24 + "] 4/4")
