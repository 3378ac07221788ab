"""Command-line modules stand apart from the library (issue 12, item 4).

A *CLI module* is a ``cli.py``, a ``*_cli.py`` or a ``__main__.py``: it parses arguments and
prints. Every other module of the packages below is *library* and must import neither click
nor a CLI module, not even lazily inside a function (the scan walks the whole AST), so that
``ci.gate`` or ``report.gate_page`` never take their core from a click command.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("edsr", "verification", "falsification", "report", "ci", "property_tests",
            "benchmarks")


def is_cli_module(path: Path) -> bool:
    """True for a command-line module: ``cli.py``, ``*_cli.py`` or ``__main__.py``."""
    return path.name in ("cli.py", "__main__.py") or path.stem.endswith("_cli")


def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imported(root: Path, path: Path, tree: ast.AST) -> list[tuple[int, str]]:
    """(line, absolute dotted name) of everything a module imports, relative imports resolved;
    for ``from X import a`` both ``X`` and ``X.a`` (``a`` may be a submodule)."""
    package = _module_name(root, path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            mod = ".".join([*base, *([node.module] if node.module else [])])
            out.append((node.lineno, mod))
            out += [(node.lineno, f"{mod}.{a.name}" if mod else a.name) for a in node.names]
    return out


def _is_cli_name(name: str) -> bool:
    last = name.rsplit(".", 1)[-1]
    return name == "click" or name.startswith("click.") or last in ("cli", "__main__") \
        or last.endswith("_cli")


def violations(root: Path, packages: tuple[str, ...] = PACKAGES) -> list[str]:
    """``path:line imports NAME`` for each library module that imports click or a CLI module."""
    found = []
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            if is_cli_module(path):
                continue
            tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
            for line, name in _imported(root, path, tree):
                if _is_cli_name(name):
                    found.append(f"{path.relative_to(root)}:{line} imports {name}")
    return found


def test_no_library_module_imports_click_or_a_cli_module() -> None:
    assert violations(ROOT) == []


def test_the_scan_sees_modules_of_every_package() -> None:
    # positive control: the scan reads the real library (ci.gate among it)
    scanned = {p.relative_to(ROOT).as_posix() for pkg in PACKAGES
               for p in (ROOT / pkg).rglob("*.py") if not is_cli_module(p)}
    assert {"ci/gate.py", "report/gate_page.py", "edsr/replay.py"} <= scanned
    assert not {"ci/cli.py", "edsr/replay_cli.py", "edsr/__main__.py"} & scanned


def test_a_planted_import_of_a_cli_module_fails(tmp_path: Path) -> None:
    # negative control: the imports a developer would really write, each caught
    (tmp_path / "edsr").mkdir()
    (tmp_path / "edsr" / "__init__.py").write_text("")
    (tmp_path / "edsr" / "replay_cli.py").write_text("import click\n")
    (tmp_path / "edsr" / "cli.py").write_text("import click\n")
    (tmp_path / "ci").mkdir()
    (tmp_path / "ci" / "gate.py").write_text(
        "def replay_check():\n    from edsr.replay_cli import rerun\n")
    (tmp_path / "ci" / "junit.py").write_text("from . import cli\n")
    (tmp_path / "edsr" / "sim.py").write_text("from .cli import emit_json\n")
    (tmp_path / "edsr" / "fmt.py").write_text("import click.testing\n")
    found = violations(tmp_path, ("edsr", "ci"))
    assert found == ["edsr/fmt.py:1 imports click.testing",
                     "edsr/sim.py:1 imports edsr.cli",
                     "ci/gate.py:2 imports edsr.replay_cli",
                     "ci/junit.py:1 imports ci.cli"], found
