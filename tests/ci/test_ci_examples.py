"""ci/examples/: the GitHub Actions and GitLab CI definitions parse, run the README's two
commands and the gate, use only subcommands and options that exist, and publish every JUnit
file and the counterexample MCAPs they write."""

from __future__ import annotations

import re
import shlex
from pathlib import Path
from typing import Any

import click
import pytest
import yaml

from edsr.cli import main

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "ci" / "examples"


def readme_commands() -> list[str]:
    """The command lines of the README's first bash block (install and run; test)."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"```bash\n(.*?)```", text, re.S)
    assert block, "README.md lost its first ```bash block"
    lines = [ln.strip() for ln in block.group(1).splitlines()]
    return [ln for ln in lines if ln and not ln.startswith("#")]


def github_commands(doc: dict[str, Any]) -> tuple[list[str], list[str], list[str]]:
    """(run lines, uploaded artifact paths, JUnit report paths) of a workflow."""
    runs, uploads, reports = [], [], []
    for job in doc["jobs"].values():
        for step in job["steps"]:
            if "run" in step:
                runs.append(" ".join(step["run"].split()))
            uses = step.get("uses", "")
            if uses.startswith("actions/upload-artifact"):
                uploads += step["with"]["path"].split()
            if uses.startswith("mikepenz/action-junit-report"):
                reports += step["with"]["report_paths"].split()
    return runs, uploads, reports


def gitlab_commands(doc: dict[str, Any]) -> tuple[list[str], list[str], list[str]]:
    runs, uploads, reports = [], [], []
    for job in doc.values():
        if not isinstance(job, dict) or "script" not in job:
            continue
        runs += [" ".join(s.split()) for s in job["script"] + job.get("after_script", [])]
        uploads += job["artifacts"]["paths"]
        reports += job["artifacts"]["reports"]["junit"]
    return runs, uploads, reports


def _options(cmd: click.Command) -> set[str]:
    return {o for p in cmd.params for o in (*p.opts, *p.secondary_opts)}


#: The Pythons a definition may call: the machine's, or the .venv the README commands make.
PYTHONS = (["python3"], [".venv/bin/python"])


def problems(runs: list[str], uploads: list[str], reports: list[str]) -> list[str]:
    """Everything wrong with a CI definition, as messages (empty when it is right)."""
    out = []
    ctx = click.Context(main)
    for cmd in readme_commands():
        if not any(cmd in r for r in runs):
            out.append(f"README command not run: {cmd}")
    junit_written = []
    for line in runs:
        for part in re.split(r"&&|\|\||;", line):
            words = shlex.split(part)
            if words[:1] in PYTHONS and words[1:3] == ["-m", "edsr"] and len(words) > 3:
                sub = main.get_command(ctx, words[3])
                if sub is None or words[3] not in main.list_commands(ctx):
                    out.append(f"no subcommand edsr {words[3]}")
                    continue
                known = _options(sub)
                for w in words[4:]:
                    if w.startswith("--") and w.split("=")[0] not in known:
                        out.append(f"edsr {words[3]} has no option {w}")
                if "--junit" in words:
                    junit_written.append(words[words.index("--junit") + 1])
            if words[:1] in PYTHONS and words[1:3] == ["-m", "pytest"]:
                junit_written += [w.split("=", 1)[1] for w in words
                                  if w.startswith("--junitxml=")]
            falsify = words[:1] in PYTHONS and words[1:4] == ["-m", "edsr", "falsify"]
            if falsify and "--out" in words:
                cx = words[words.index("--out") + 1]
                if not any(u.startswith(cx) and u.endswith(".mcap") for u in uploads):
                    out.append(f"counterexample MCAPs under {cx} are not published")
    if not any(re.search(r"python3? -m edsr gate", r) and "--junit" in r for r in runs):
        out.append("the gate does not run with --junit")
    if not any(w.startswith("--junitxml=") for r in runs for w in r.split()):
        out.append("pytest writes no JUnit")
    for path in junit_written:
        if path not in uploads:
            out.append(f"JUnit file {path} is not published as an artifact")
        if path not in reports:
            out.append(f"JUnit file {path} is not reported to the CI server")
    return out


@pytest.mark.parametrize(("name", "reader"), [("github-actions.yml", github_commands),
                                              ("gitlab-ci.yml", gitlab_commands)])
def test_ci_example_runs_the_readme_commands_and_the_gate(name: str, reader: Any) -> None:
    doc = yaml.safe_load((EXAMPLES / name).read_text())
    runs, uploads, reports = reader(doc)
    assert problems(runs, uploads, reports) == []
    assert len(reports) == 2


def test_github_workflow_has_a_trigger() -> None:
    doc = yaml.safe_load((EXAMPLES / "github-actions.yml").read_text())
    assert doc.get("on", doc.get(True))  # YAML 1.1 reads the key `on` as True


def test_the_checker_catches_broken_definitions() -> None:
    """Negative controls: a typo in a subcommand or option, a lost README command, an
    unpublished JUnit file or counterexample directory."""
    doc = yaml.safe_load((EXAMPLES / "gitlab-ci.yml").read_text())
    runs, uploads, reports = gitlab_commands(doc)
    assert problems([r.replace("edsr gate", "edsr gates") for r in runs], uploads, reports)
    assert problems([r.replace("--junit ", "--junit-xml ") for r in runs], uploads, reports)
    assert problems([r for r in runs if "edsr simulate" not in r], uploads, reports)
    assert problems(runs, [u for u in uploads if "gate" not in u], reports)
    assert problems(runs, uploads, [r for r in reports if "pytest" not in r])
    assert problems(runs, [u for u in uploads if not u.endswith(".mcap")], reports)
