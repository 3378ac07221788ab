"""The README's two commands: each makes its own .venv (PEP 668 machines refuse a bare
``pip install``), and .ci/run runs command 2 exactly as the README writes it."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> dict[str, str]:
    text = (ROOT / "README.md").read_text()
    return dict(re.findall(r"^# ([12])\. .*\n(.+)$", text, flags=re.M))


def test_both_commands_create_and_use_their_own_venv() -> None:
    cmds = readme_commands()
    assert set(cmds) == {"1", "2"}
    for cmd in cmds.values():
        steps = [s.strip() for s in cmd.split("&&")]
        assert steps[0] == "python3 -m venv .venv"
        assert all(s.startswith(".venv/bin/python -m ") for s in steps[1:]), cmd
    assert cmds["1"].endswith("-m edsr simulate") and cmds["2"].endswith("-m pytest -q")


def test_ci_run_reads_command_2_from_the_readme() -> None:
    script = (ROOT / ".ci" / "run").read_text()
    extract = re.search(r"test_command=\$\((.+)\)$", script, flags=re.M)
    assert extract is not None
    got = subprocess.run(["bash", "-c", extract.group(1)], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout.strip()
    assert got == readme_commands()["2"]
    assert 'eval "$test_command"' in script
