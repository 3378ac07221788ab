"""How many local worker processes a command may start.

Every process pool of the suite (``simulate_many``, a falsification campaign's
``--workers``, the gate's ``[gate] workers``, ``edsr report --workers``) is capped at
:data:`MAX_WORKERS_PER_CPU` per CPU: a worker is a process with its own copy of the model
(~190 MB resident, measured on a spawned falsification worker), so more would only compete for
the CPUs, and a typo such as ``--workers 500`` would exhaust the machine's memory.
"""

from __future__ import annotations

import os

#: Local worker processes allowed per CPU.
MAX_WORKERS_PER_CPU = 4


def worker_limit() -> int:
    """The most local worker processes a command may start on this machine."""
    return MAX_WORKERS_PER_CPU * (os.cpu_count() or 1)


def too_many_workers(workers: int, option: str) -> str | None:
    """Why ``workers`` is too many (a message naming ``option`` and the limit), or None."""
    limit = worker_limit()
    if workers <= limit:
        return None
    return (f"{option} {workers} is more than {MAX_WORKERS_PER_CPU} per CPU of this machine "
            f"({os.cpu_count() or 1} CPUs, so at most {limit}); each worker is a process with "
            "its own copy of the model (~190 MB), so more would only exhaust memory; use at "
            f"most {limit}")
