"""The checker is solver-free, and edsr never imports verification."""

import ast
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]

CHECK = """
import sys
import verification.checker, verification.claims, verification.refute as _r  # noqa
"""


def test_checker_imports_no_solver():
    code = (
        "import sys\n"
        "import verification.checker, verification.claims, verification.conditions\n"
        "from verification.claims import CLAIMS\n"
        "from verification.certificates import IdentityCertificate\n"
        "from verification.checker import check\n"
        "[check(c, IdentityCertificate(claim=c.name)) for c in CLAIMS if c.relation == '==']\n"
        "bad = [m for m in ('cvxpy', 'scipy.optimize', 'clarabel', 'scs', 'highspy')\n"
        "       if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    assert out.stdout.strip() == ""


def _imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            yield ("." * node.level) + (node.module or "")


def test_checker_source_imports_only_solver_free_modules():
    allowed_local = {".certificates", ".errors", ".poly", ".precision", ".spec", ".status",
                     ".exact", ".cells"}
    mods = set(_imports(ROOT / "verification" / "checker.py"))
    local = {m for m in mods if m.startswith(".")}
    assert local <= allowed_local
    assert not {m for m in mods if m.split(".")[0] in ("cvxpy", "scipy", "clarabel", "scs")}
    # the cell checker (verification/cells.py) imports the standard library only
    cells = set(_imports(ROOT / "verification" / "cells.py"))
    assert cells <= {"__future__", "itertools", "math", "dataclasses", "fractions"}, cells


def test_edsr_does_not_import_verification():
    for path in (ROOT / "edsr").rglob("*.py"):
        for mod in _imports(path):
            assert not mod.startswith("verification"), path
