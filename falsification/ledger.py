"""The campaign ledger: a small sqlite file that makes ``--resume`` lose nothing.

Every finished simulation (run, sim index, point, robustness) is committed as it completes,
so a campaign killed at any moment resumes without redoing or losing finished simulations.
The optimizers are deterministic in their seed, so a resumed run re-asks the same points and
the ledger answers them; a point that does not match its stored value means the campaign was
started differently, and is an error.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import threading
from pathlib import Path
from typing import Any

from .errors import InvalidCampaign
from .executors import Outcome

LEDGER_NAME = "ledger.sqlite"
_TABLES = {"meta", "sims", "counterexamples"}
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS sims (run INTEGER, sim INTEGER, point TEXT NOT NULL,
    robustness REAL, status TEXT NOT NULL, error TEXT NOT NULL, PRIMARY KEY (run, sim));
CREATE TABLE IF NOT EXISTS counterexamples (run INTEGER PRIMARY KEY, sim INTEGER,
    path TEXT NOT NULL);
"""


class Ledger:
    """Thread-safe access to ``DIR/ledger.sqlite``; each write is its own transaction."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        try:
            self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
            tables = {r[0] for r in self._db.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'")}
            if tables - _TABLES or (tables and not tables & _TABLES):
                # another program's database: a --resume added our tables to it and started
                # afresh
                raise self._not_a_ledger(f"it is an sqlite database with the tables "
                                         f"{', '.join(sorted(tables))}")
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=NORMAL")  # WAL + NORMAL survives a kill
            self._db.executescript(_SCHEMA)
        except sqlite3.DatabaseError as exc:  # not sqlite, truncated, or cannot be opened
            raise self._not_a_ledger(str(exc)) from None

    def _not_a_ledger(self, why: str) -> InvalidCampaign:
        return InvalidCampaign(
            f"--out {str(self.path.parent)!r}: {self.path.name} is not a campaign ledger that "
            f"can be opened ({why}); give another --out, or remove the file to start afresh",
            field="--out")

    def close(self) -> None:
        with self._lock:
            self._db.close()

    # -- configuration ---------------------------------------------------------------------
    def get_meta(self, key: str) -> Any:
        with self._lock:
            row = self._db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        try:
            return None if row is None else json.loads(row[0])
        except (json.JSONDecodeError, TypeError, RecursionError):
            raise self._not_a_ledger(f"its {key!r} record is not JSON") from None

    def set_meta(self, key: str, value: Any) -> None:
        with self._lock:
            self._db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                             (key, json.dumps(value, sort_keys=True)))

    def get_dict(self, key: str) -> dict[str, Any] | None:
        """The ``key`` record, which must be a JSON object (hand-edited to ``[1, 2]``, it was
        an internal error: ``TypeError``); None when there is none."""
        value = self.get_meta(key)
        if value is not None and not isinstance(value, dict):
            raise self._not_a_ledger(f"its {key!r} record is not a JSON object")
        return value

    def has_campaign(self) -> bool:
        """Whether a campaign was started here: its config is stored. A ledger killed before
        that (the file and its tables only) holds no campaign."""
        return self.get_dict("config") is not None

    def start(self, config: dict[str, Any], args: dict[str, Any]) -> None:
        """:meth:`check_config`, then store ``args``: the config and the arguments are
        committed in one transaction, so a kill leaves both or neither."""
        stored = self.get_dict("config")
        if stored is not None:
            self._compare(stored, config)
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                if stored is None:
                    self._db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                                     ("config", json.dumps(config, sort_keys=True)))
                self._db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)",
                                 ("args", json.dumps(args, sort_keys=True)))
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    def check_config(self, config: dict[str, Any]) -> None:
        """Store ``config`` on first use; afterwards refuse a different one, naming the key."""
        stored = self.get_dict("config")
        if stored is None:
            self.set_meta("config", config)
            return
        self._compare(stored, config)

    def _compare(self, stored: dict[str, Any], config: dict[str, Any]) -> None:
        fresh = json.loads(json.dumps(config, sort_keys=True))
        for key in sorted(set(stored) | set(fresh)):
            if key == "optimizer_options" and _options(stored.get(key)) == _options(
                    fresh.get(key)):
                continue  # the same options in another order or spelling (beta=3, beta=3.0)
            if stored.get(key) != fresh.get(key):
                where, there, now = _difference(key, stored.get(key), fresh.get(key))
                raise InvalidCampaign(
                    f"--resume: the campaign in {self.path.parent} was started with a different "
                    f"{where} ({_short(there)} there, {_short(now)} now); resume with the "
                    "original arguments or pick a new --out")

    # -- simulations -----------------------------------------------------------------------
    def sims(self, run: int) -> dict[int, tuple[str, Outcome]]:
        with self._lock:
            rows = self._db.execute("SELECT sim, point, robustness, status, error FROM sims "
                                    "WHERE run = ?", (run,)).fetchall()
        try:
            return {s: (p, _outcome(r, st, e)) for s, p, r, st, e in rows}
        except (ValueError, TypeError, AttributeError, RecursionError):  # JSONDecodeError too
            raise self._not_a_ledger(f"a simulation record of run {run} is unreadable") from None

    def record(self, run: int, sim: int, point_key: str, outcome: Outcome) -> None:
        # sqlite stores +-inf as REAL exactly; NaN can only be NULL, read back as NaN.
        r = None if math.isnan(outcome.robustness) else outcome.robustness
        with self._lock:
            self._db.execute("INSERT OR REPLACE INTO sims VALUES (?, ?, ?, ?, ?, ?)",
                             (run, sim, point_key, r, outcome.status,
                              outcome.error or _PARTS + json.dumps(outcome.parts)))

    def count(self) -> int:
        with self._lock:
            return int(self._db.execute("SELECT COUNT(*) FROM sims").fetchone()[0])

    # -- counterexamples -------------------------------------------------------------------
    def counterexample(self, run: int) -> tuple[int, str] | None:
        with self._lock:
            row = self._db.execute("SELECT sim, path FROM counterexamples WHERE run = ?",
                                   (run,)).fetchone()
        # a path in the campaign directory is stored relative to it (a copy of the directory
        # reported the original's files); an absolute one (older ledgers, other sinks) as is
        return None if row is None else (int(row[0]), str(self.path.parent / str(row[1])))

    def set_counterexample(self, run: int, sim: int, path: str) -> None:
        rel = os.path.relpath(os.path.abspath(path), os.path.abspath(self.path.parent))
        stored = path if rel == os.pardir or rel.startswith(os.pardir + os.sep) else rel
        with self._lock:
            self._db.execute("INSERT OR REPLACE INTO counterexamples VALUES (?, ?, ?)",
                             (run, sim, stored))


#: An ok simulation's ``error`` column holds its per-conjunct robustness, after this prefix.
_PARTS = "parts:"


#: The statuses an :class:`~falsification.executors.Outcome` can have.
_STATUSES = ("ok", "error", "failed")


def _outcome(r: Any, status: Any, error: Any) -> Outcome:
    """The stored columns as an Outcome; TypeError when one has the wrong type (a robustness
    'abc' was an internal error, "must be real number, not str")."""
    if (r is not None and (isinstance(r, bool) or not isinstance(r, (int, float)))) \
            or status not in _STATUSES or not isinstance(error, str):
        raise TypeError("a column has the wrong type")
    parts: tuple[float, ...] = ()
    if error.startswith(_PARTS):
        parts, error = tuple(float(v) for v in json.loads(error[len(_PARTS):])), ""
    return Outcome(robustness=math.nan if r is None else float(r), status=status, error=error,
                   parts=parts)


def _options(pairs: Any) -> dict[str, Any] | None:
    """``[[key, text], ...]`` as ``{key: value}``, the last of a repeated key winning (as the
    optimizer takes them); None when they are not such pairs."""
    from .optimizers import option_literal

    try:
        return {str(k): option_literal(str(v)) for k, v in pairs or ()}
    except (TypeError, ValueError):
        return None


def _difference(key: str, a: Any, b: Any) -> tuple[str, Any, Any]:
    """The dotted path of the first place where ``a`` and ``b`` differ, and their values
    there (two scenarios that differ in one field were shown as the same truncated text)."""
    while isinstance(a, dict) and isinstance(b, dict):
        keys = [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
        if not keys:
            break
        key, a, b = f"{key}.{keys[0]}", a.get(keys[0]), b.get(keys[0])
    return key, a, b


def _short(v: Any) -> str:
    text = json.dumps(v, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + "..."
