"""The docs name the options, defaults and scenario keys that the code has (and the reverse).

docs/CLI.md gives every subcommand a section headed by its synopsis, ``## `edsr NAME
[--opt X]...` ``; docs/FALSIFICATION.md and docs/REPORT.md repeat the synopsis of theirs, and
FALSIFICATION.md has a table of every flag with its default. These tests read those lines and
the click commands themselves (``edsr.cli.main``, the entry-point subcommands included), so an
option added without its doc line, a doc naming an option that is gone or renamed, or a default
changed on one side only, fails here; and every ``section.field`` that a doc tells a user to
``--set`` (or that MODEL_CHOICES.md lists as a field) must be a field of the scenario.
"""

from __future__ import annotations

import re
from pathlib import Path

import click
import pytest

from edsr.cli import main
from edsr.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: ``--opt`` or ``-o`` in a synopsis (not the inside of a word such as ``edsr-run``).
_OPTION = re.compile(r"(?<![\w-])(--?[a-z][\w-]*)")


def _commands() -> dict[str, click.Command]:
    ctx = click.Context(main)
    cmds = {name: main.get_command(ctx, name) for name in main.list_commands(ctx)}
    return {name: cmd for name, cmd in cmds.items() if cmd is not None}


def _options(cmd: click.Command) -> list[tuple[str, ...]]:
    """Each option's spellings (``("-o", "--output")``), ``--help`` left out."""
    return [tuple(p.opts) + tuple(p.secondary_opts) for p in cmd.params
            if isinstance(p, click.Option) and "--help" not in p.opts]


def synopsis_mismatches(cmd: click.Command, synopsis: str) -> tuple[list[str], list[str]]:
    """(options of ``cmd`` the synopsis does not name, names in it that ``cmd`` lacks)."""
    named = set(_OPTION.findall(synopsis))
    spellings = _options(cmd)
    missing = [s[-1] if len(s) > 1 else s[0] for s in spellings if not named & set(s)]
    unknown = sorted(named - {o for s in spellings for o in s})
    return missing, unknown


def cli_md_synopses(text: str) -> dict[str, str]:
    """``{command: synopsis}`` from docs/CLI.md's ``## `edsr NAME ...` `` headings."""
    return {m[1]: m[2] for m in re.finditer(r"^## `edsr (\w+)([^`]*)`", text, re.M)}


COMMANDS = _commands()
CLI_MD = (DOCS / "CLI.md").read_text()


def test_every_subcommand_has_its_section_in_cli_md() -> None:
    assert sorted(cli_md_synopses(CLI_MD)) == sorted(COMMANDS)
    for spellings in _options(main):  # edsr's own: --version
        assert any(f"`edsr {o}`" in CLI_MD for o in spellings), spellings


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_cli_md_synopsis_names_exactly_the_commands_options(name: str) -> None:
    synopsis = cli_md_synopses(CLI_MD)[name]
    missing, unknown = synopsis_mismatches(COMMANDS[name], synopsis)
    assert (missing, unknown) == ([], []), (
        f"docs/CLI.md's '## `edsr {name} ...`' lacks {missing} and names {unknown}, which "
        f"`edsr {name}` does not have")


def test_a_drifted_synopsis_is_caught() -> None:
    """Negative control: an option dropped from the synopsis, one that does not exist."""
    synopsis = cli_md_synopses(CLI_MD)["replay"]
    assert synopsis_mismatches(COMMANDS["replay"], synopsis.replace("[--tolerance X]", "")) \
        == (["--tolerance"], [])
    assert synopsis_mismatches(COMMANDS["replay"], synopsis + " [--frobnicate]") \
        == ([], ["--frobnicate"])


def synopsis_shape(synopsis: str) -> dict[str, tuple[bool, bool]]:
    """``{option: (optional, repeatable)}``: optional inside ``[...]``, repeatable with ``...``
    after the brackets or inside them (``[--set KEY=VALUE]...``, ``[--set ...]``)."""
    shape: dict[str, tuple[bool, bool]] = {}
    for m in re.finditer(r"\[[^\[\]]*\](?:\.\.\.)?|" + _OPTION.pattern, synopsis):
        token = m.group(0)
        if token.startswith("["):
            shape.update(dict.fromkeys(_OPTION.findall(token), (True, "..." in token)))
        else:
            shape[token] = (False, False)
    return shape


#: Required in use though not to click: a ``--resume`` takes it from the ledger (docs/CLI.md).
_REQUIRED_IN_THE_BODY = {("falsify", "--controller")}


def shape_mismatches(name: str, cmd: click.Command, synopsis: str) -> list[str]:
    shape = synopsis_shape(synopsis)
    wrong = []
    for p in cmd.params:
        named = [o for o in (*p.opts, *getattr(p, "secondary_opts", ())) if o in shape]
        if not isinstance(p, click.Option) or not named:
            continue
        optional, repeatable = shape[named[0]]
        required = p.required or (name, p.opts[0]) in _REQUIRED_IN_THE_BODY
        if optional == required or repeatable != p.multiple:
            wrong.append(f"{named[0]}: the doc has optional={optional} repeatable={repeatable}"
                         f", the command required={required} multiple={p.multiple}")
    return wrong


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_cli_md_synopsis_marks_required_and_repeatable_options(name: str) -> None:
    assert shape_mismatches(name, COMMANDS[name], cli_md_synopses(CLI_MD)[name]) == []


def test_a_wrongly_bracketed_option_is_caught() -> None:
    synopsis = cli_md_synopses(CLI_MD)["certify"]
    assert shape_mismatches("certify", COMMANDS["certify"],
                            synopsis.replace("[--claim NAME]...", "[--claim NAME]")) == [
        "--claim: the doc has optional=True repeatable=False, the command required=False "
        "multiple=True"]
    synopsis = cli_md_synopses(CLI_MD)["figures"]
    assert len(shape_mismatches("figures", COMMANDS["figures"],
                                synopsis.replace("--out DIR", "[--out DIR]"))) == 1


def _code_block_after(text: str, heading: str) -> str:
    """The first fenced block after ``heading``, its continuation lines joined."""
    rest = text[text.index(heading):]
    block = rest.split("```", 2)[1]
    return block.replace("\\\n", " ")


@pytest.mark.parametrize(("doc", "heading", "name"), [
    ("FALSIFICATION.md", "# Falsification", "falsify"),
    ("REPORT.md", "# A verification report", "report"),
])
def test_the_usage_blocks_of_the_other_docs_match(doc: str, heading: str, name: str) -> None:
    usage = _code_block_after((DOCS / doc).read_text(), heading)
    synopsis = next(line for line in usage.replace("\n  ", " ").splitlines()
                    if line.startswith(f"edsr {name}"))
    assert synopsis_mismatches(COMMANDS[name], synopsis) == ([], [])


def test_every_option_gate_md_shows_exists() -> None:
    block = _code_block_after((DOCS / "GATE.md").read_text(), "# The CI safety")
    named = {o for line in block.splitlines() for o in _OPTION.findall(line.split("#")[0])}
    known = {o for s in _options(COMMANDS["gate"]) for o in s}
    assert named - known == set()


def falsify_flag_table(text: str) -> dict[str, str]:
    """``{--flag: default}`` from FALSIFICATION.md's flag table (the default cell, backticks
    stripped, up to its first space)."""
    rows = re.findall(r"^\| `(--[\w-]+)` \| ([^|]*) \|", text, re.M)
    return {flag: cell.strip().strip("`").split(" ")[0].strip("`") for flag, cell in rows}


def test_falsification_md_flag_table_has_every_option_with_its_default() -> None:
    table = falsify_flag_table((DOCS / "FALSIFICATION.md").read_text())
    params = {p.opts[0]: p for p in COMMANDS["falsify"].params
              if isinstance(p, click.Option) and p.opts[0] not in ("--help", "--json")}
    assert sorted(table) == sorted(params)
    wrong = {flag: (table[flag], params[flag].default) for flag in table
             if isinstance(params[flag].default, (int, float, str))
             and not isinstance(params[flag].default, bool)
             and table[flag] != str(params[flag].default)}
    assert {"--budget", "--space", "--optimizer"} <= {
        f for f in table if isinstance(params[f].default, (int, str))}  # some are compared
    assert wrong == {}, "default in docs/FALSIFICATION.md, in the command"


def test_a_drifted_default_is_caught() -> None:
    text = (DOCS / "FALSIFICATION.md").read_text().replace("| `--budget` | 300 |",
                                                           "| `--budget` | 100 |")
    assert falsify_flag_table(text)["--budget"] == "100"


def _documented_keys() -> dict[str, set[str]]:
    """Every ``--set section.field=`` of README.md and docs/*.md, and every field that
    MODEL_CHOICES.md's tables list (their third column), by file."""
    keys: dict[str, set[str]] = {}
    for path in [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]:
        text = path.read_text()
        found = set(re.findall(r"--set\s+[\"']?([a-z_]+\.[a-z_0-9]+)\s*=", text))
        found.discard("section.field")  # CLI.md's placeholder
        if path.name == "MODEL_CHOICES.md":
            for row in re.findall(r"^\|([^\n]*)\|$", text, re.M):
                cells = row.split(" | ")
                if len(cells) >= 4:
                    found |= set(re.findall(r"`([a-z]+\.[a-z_0-9]+)`", cells[2]))
        keys[path.name] = found
    return keys


def unknown_keys(keys: dict[str, set[str]]) -> dict[str, list[str]]:
    fields = load_scenario("paper").to_dict()
    bad = {doc: sorted(k for k in found if not (
        isinstance(fields.get(k.split(".")[0]), dict) and k.split(".")[1] in
        fields[k.split(".")[0]])) for doc, found in keys.items()}
    return {doc: ks for doc, ks in bad.items() if ks}


def test_every_scenario_key_the_docs_name_is_a_field() -> None:
    keys = _documented_keys()
    assert sum(len(v) for v in keys.values()) > 30  # the pattern still finds them
    assert {"cbf.robust_min", "qp.on_infeasible", "compensator.rho_drift"} \
        <= keys["MODEL_CHOICES.md"]
    assert unknown_keys(keys) == {}


def test_a_misspelt_key_is_caught() -> None:
    assert unknown_keys({"X.md": {"cbf.robust_mn", "qp.on_infeasible"}}) == \
        {"X.md": ["cbf.robust_mn"]}


def resume_takes(text: str) -> set[str]:
    """The flags FALSIFICATION.md's ``--resume`` row says a resume takes from the ledger
    (the backticked names after "taken from its ledger:", up to the sentence's end)."""
    row = re.search(r"^\| `--resume` \|[^\n]*$", text, re.M)
    assert row, "FALSIFICATION.md has no --resume row"
    listed = re.search(r"taken from its ledger: ([^.]*)\.", row[0])
    assert listed, "the --resume row does not list what it takes from the ledger"
    return set(re.findall(r"`([^`]+)`", listed[1]))


def test_the_resume_row_names_exactly_the_flags_resume_takes_from_the_ledger() -> None:
    """The row said "flags not given again are taken from it", but --workers and --executor
    are not stored (a bare --resume ran serially). It must list the stored ones, exactly, and
    say those two are not."""
    from falsification.cli import _CAMPAIGN_ARGS

    flag = {p.name: (p.opts[0] if isinstance(p, click.Option) else str(p.name).upper())
            for p in COMMANDS["falsify"].params}
    text = (DOCS / "FALSIFICATION.md").read_text()
    assert resume_takes(text) == {flag[name] for name in _CAMPAIGN_ARGS}
    assert not {"--workers", "--executor"} & {flag[name] for name in _CAMPAIGN_ARGS}
    row = re.search(r"^\| `--resume` \|[^\n]*$", text, re.M)
    assert row and "`--workers` and `--executor` are not stored" in row[0]


def test_a_resume_row_missing_a_stored_flag_is_caught() -> None:
    text = (DOCS / "FALSIFICATION.md").read_text()
    row = re.search(r"^\| `--resume` \|[^\n]*$", text, re.M)
    assert row and "--seed" in resume_takes(text)
    dropped = text.replace(row[0], row[0].replace("`--seed`, ", ""))
    assert resume_takes(dropped) == resume_takes(text) - {"--seed"}


def test_no_schema_declares_a_key_twice() -> None:
    """A JSON object with a key twice parses (the last one wins), so a schema could carry two
    descriptions of one key and the first silently stop counting (two patches once each
    added ``qp_backup_counts`` to simulate's schema, 2026-12-25)."""
    import json

    def unique(pairs: list[tuple[str, object]]) -> dict[str, object]:
        keys = [k for k, _ in pairs]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        assert not dup, f"duplicate keys {dup}"
        return dict(pairs)

    schemas = sorted((ROOT / "docs" / "schemas").glob("*.json"))
    assert schemas
    for path in schemas:
        json.loads(path.read_text(), object_pairs_hook=unique)
