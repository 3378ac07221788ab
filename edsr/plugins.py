"""Import-path plug-ins: the one loader behind every registry of ``"module:attribute"`` strings.

QP backends, controllers, optimizers, objectives and space builders are registered as
import paths and imported only when used (STYLE.md, rule 4); each registry keeps its own error
message and calls :func:`load_object`.

Example
-------
>>> load_object("math:pi")
3.141592653589793
"""

from __future__ import annotations

import importlib
from typing import Any


def load_object(path: str) -> Any:
    """The object named by ``"package.module:attribute[.attribute...]"``, imported on demand.

    Raises
    ------
    ImportError, AttributeError
        The module cannot be imported, or it has no such attribute.
    ValueError
        ``path`` is not of the form ``module:attribute``.
    """
    module, sep, attr = path.partition(":")
    if not (sep and module and attr):
        raise ValueError(f"{path!r} is not an import path of the form package.module:attribute")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj
