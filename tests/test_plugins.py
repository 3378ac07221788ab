"""``pkg.mod:attr`` plug-in references: every way one can fail is a PluginError naming the
reference (exit 2 on the CLI), and the message says whose fault it is: the reference's (no
such module, no such attribute) or the plug-in's (its module does not import)."""

from __future__ import annotations

from pathlib import Path

import pytest

from edsr.errors import PluginError
from edsr.plugins import load_callable

_BROKEN = {
    "pl_syntax": "def f(:\n",
    "pl_raises": "raise RuntimeError('boom at import')\n",
    "pl_missing_dep": "import nonexistent_dep_xyz  # noqa\n\ndef f(a, b):\n    return a\n",
    "pl_exits": "import sys\nsys.exit(0)\n",
    "pl_bad_attr": "import os\nos.no_such_thing\n",
}


@pytest.fixture()
def plugins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    for name, text in _BROKEN.items():
        (tmp_path / f"{name}.py").write_text(text)
    (tmp_path / "pl_good.py").write_text("def f(a, b):\n    return a\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


@pytest.mark.parametrize(("module", "why"), [
    ("pl_syntax", "raised SyntaxError"),
    ("pl_raises", "raised RuntimeError: boom at import"),
    ("pl_missing_dep", "imports 'nonexistent_dep_xyz', which is not installed"),
    ("pl_exits", "raised SystemExit"),
    ("pl_bad_attr", "raised AttributeError"),
])
def test_a_plugin_module_that_does_not_import_is_the_plugins_fault(plugins: Path, module: str,
                                                                   why: str) -> None:
    """A SyntaxError or RuntimeError in the plug-in's module was an internal error (exit 3),
    a SystemExit ended the command with the plug-in's code, and a missing dependency of the
    plug-in said "check the module path", which was right."""
    with pytest.raises(PluginError) as info:
        load_callable(f"{module}:f", role="--optimizer", expected="a class", args=2)
    msg = str(info.value)
    assert f"--optimizer '{module}:f'" in msg and why in msg, msg
    assert "fault of the plug-in" in msg and "check the module path" not in msg, msg
    assert info.value.field == "--optimizer"


@pytest.mark.parametrize(("path", "why"), [
    ("no_such_module_xyz:f", "cannot be imported: there is no module 'no_such_module_xyz'"),
    ("os.no_such_sub:f", "cannot be imported: there is no module 'os.no_such_sub'"),
    ("pl_good:nope", "cannot be imported: module 'pl_good' has no attribute 'nope'"),
    ("pl_good", "is not of the form package.module:attribute"),
])
def test_a_reference_that_names_nothing_is_the_references_fault(plugins: Path, path: str,
                                                                why: str) -> None:
    with pytest.raises(PluginError) as info:
        load_callable(path, role="builder", expected="a function", args=2)
    msg = str(info.value)
    assert f"builder {path!r}" in msg and why in msg, msg
    assert "fault of the plug-in" not in msg, msg


def test_a_good_reference_loads(plugins: Path) -> None:
    assert load_callable("pl_good:f", role="builder", expected="a function", args=2)(1, 2) == 1
