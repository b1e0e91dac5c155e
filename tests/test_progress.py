"""Stage progress on a terminal (curvhist.progress)."""

from __future__ import annotations

import io
import re

from curvhist.progress import Progress


class FakeTerminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_draws_on_a_terminal_only():
    screen = FakeTerminal()
    with Progress(["a", "b"], stream=screen, interval=0.01) as progress:
        progress.start("a")
        progress.finish("a", 0.5)
        progress.start("b")
    text = screen.getvalue()
    assert "[##########----------] 2/2 b" in text
    assert re.search(r"\n?\r\x1b\[2K  a +0\.500 s\n", text)
    assert "stopped" in text  # b never finished
    pipe = io.StringIO()
    with Progress(["a"], stream=pipe) as progress:
        progress.start("a")
        progress.finish("a", 0.1)
    assert pipe.getvalue() == ""
    quiet = FakeTerminal()
    with Progress(["a"], stream=quiet, enabled=False) as progress:
        progress.start("a")
    assert quiet.getvalue() == ""
