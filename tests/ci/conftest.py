"""Make ``import ci`` find the gate package, not this test folder.

``tests/`` is on ``sys.path`` under pytest's default import mode, and ``tests/ci`` (no
``__init__.py``) would then be imported as a namespace package ``ci`` ahead of the installed
editable package. With the repository root on ``sys.path`` the regular package wins.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.append(str(ROOT))
if "ci" in sys.modules and getattr(sys.modules["ci"], "__file__", None) is None:
    for name in [m for m in sys.modules if m == "ci" or m.startswith("ci.")]:
        del sys.modules[name]
