"""Silence one known warning inside a block, safely when threads run the block side by side.

``warnings.catch_warnings()`` is no tool for that: it swaps the process's one filter list on
entry and puts the saved list back on exit, so two threads inside at once restore each other's
lists (one thread's warning escapes, an "ignore" filter stays installed for the rest of the
process), and while one thread is inside, its broad filter applies to every other thread too.
:func:`ignoring` adds one narrow filter (a category, and the module the warning is attributed
to, and the start of its message) when the first thread enters and removes that filter when the
last one leaves, under a lock; it leaves every other filter as it found it.

Example
-------
>>> import warnings
>>> before = list(warnings.filters)
>>> with ignoring(UserWarning, module=__name__):
...     warnings.warn("not shown", UserWarning, stacklevel=1)
>>> warnings.filters == before
True
"""

from __future__ import annotations

import re
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, cast

#: The start of cvxpy's "Solution may be inaccurate. Try another solver, ..." (as a ``message=``
#: of :func:`ignoring`): the one cvxpy warning its callers here silence, since the status says
#: so. Its other warnings ("too many subexpressions", the DPP and infeasible-or-unbounded
#: notes), attributed to the same caller's frame, stay visible.
CVXPY_INACCURATE = r"Solution may be inaccurate"

_LOCK = threading.Lock()
#: filter entry -> [blocks inside, whether this module added the entry and so removes it].
_HOLDERS: dict[tuple[Any, ...], list[Any]] = {}


def _entry(category: type[Warning], module: str, message: str) -> tuple[Any, ...]:
    """The entry ``warnings.filterwarnings("ignore", ...)`` puts in ``warnings.filters``."""
    return ("ignore", re.compile(message, re.I) if message else None, category,
            re.compile(_module_pattern(module)) if module else None, 0)


def _module_pattern(module: str) -> str:
    return re.escape(module) + r"\Z"


@contextmanager
def ignoring(category: type[Warning], *, module: str = "", message: str = "") -> Iterator[None]:
    """Ignore warnings of ``category`` attributed to ``module`` (a module's ``__name__``,
    exactly) and whose text starts with ``message`` (a regular expression, any case), while
    any thread is inside.

    Give at least one of ``module`` and ``message``: the filter applies to every thread, and
    the narrower it is, the fewer warnings of other threads it can swallow. A filter equal to
    this one that was installed before is left in place.
    """
    if not (module or message):
        raise ValueError("ignoring() needs module= or message=; a bare category would "
                         "silence every thread's warnings of that category")
    entry = _entry(category, module, message)
    with _LOCK:
        holder = _HOLDERS.setdefault(entry, [0, False])
        if holder[0] == 0 and entry not in warnings.filters:
            warnings.filterwarnings("ignore", message=message, category=category,
                                    module=_module_pattern(module) if module else "")
            holder[1] = True
        holder[0] += 1
    try:
        yield
    finally:
        with _LOCK:
            holder[0] -= 1
            if holder[0] == 0:
                del _HOLDERS[entry]
                if holder[1] and entry in warnings.filters:   # catch_warnings may drop it
                    cast("list[Any]", warnings.filters).remove(entry)   # typeshed: Sequence
