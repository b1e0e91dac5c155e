"""The README's examples run as written on the shipped sample: every ``.venv/bin/curvhist``
line of its command-line block (in that order, from a folder holding the sample at the same
relative path) and its Python block."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys

from support import REPO

README = REPO / "README.md"


def code_block(after_heading: str, language: str) -> str:
    text = README.read_text()
    start = text.index(after_heading)
    match = re.compile(rf"```{language}\n(.*?)```", re.S).search(text, start)
    return match.group(1)


def command_lines() -> list[list[str]]:
    commands = []
    for line in code_block("## Command line", "sh").splitlines():
        words = shlex.split(line, comments=True)
        if words:
            assert words[0] == ".venv/bin/curvhist", line
            commands.append(words[1:])
    return commands


def workspace(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "samples").symlink_to(REPO / "data" / "samples")
    return tmp_path


def test_readme_commands_run_as_written(tmp_path):
    cwd = workspace(tmp_path)
    commands = command_lines()
    assert len(commands) >= 8
    for arguments in commands:
        result = subprocess.run(
            [sys.executable, "-m", "curvhist", *arguments],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert result.returncode == 0, f"{arguments}: {result.stderr}"
        assert "warning" not in result.stderr, f"{arguments}: {result.stderr}"
    assert (cwd / "out" / "report.html").is_file() and (cwd / "prims" / "primitives.json").is_file()


def test_readme_python_example_runs(tmp_path):
    cwd = workspace(tmp_path)
    source = code_block("## Python", "python")
    result = subprocess.run(
        [sys.executable, "-c", source],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert result.returncode == 0, result.stderr
    assert (cwd / "out" / "report.json").is_file()
