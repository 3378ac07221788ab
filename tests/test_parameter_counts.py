"""No function in ``edsr/`` takes more than 12 parameters (issue 12: kernel state travels as
named bundles, ``edsr.fast_loop``'s namedtuples, not as dozens of positional buffers)."""

from __future__ import annotations

import ast
from pathlib import Path

import edsr

MAX_PARAMETERS = 12


def parameter_counts(root: Path) -> dict[str, int]:
    """``{"file.py:function": number of parameters}`` for every function under ``root``."""
    counts: dict[str, int] = {}
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                a = node.args
                n = (len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
                     + (a.vararg is not None) + (a.kwarg is not None))
                counts[f"{path.relative_to(root.parent)}:{node.name}"] = n
    return counts


def test_no_function_in_edsr_takes_more_than_12_parameters() -> None:
    counts = parameter_counts(Path(edsr.__file__).parent)
    assert len(counts) > 100  # the walk saw the package
    too_many = {name: n for name, n in counts.items() if n > MAX_PARAMETERS}
    assert not too_many, too_many


def test_the_count_sees_every_kind_of_parameter(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "m.py").write_text("def f(a, /, b, *c, d, **e): pass\n", encoding="utf-8")
    assert parameter_counts(pkg) == {"pkg/m.py:f": 5}
