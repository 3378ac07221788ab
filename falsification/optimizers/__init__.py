"""Optimizers: one small interface, a registry of import-path strings loaded lazily.

An optimizer minimises robustness over the unit cube ``[0, 1]^dim``; the campaign maps unit
points to the search space. It calls ``evaluate(batch)`` with a ``(k, dim)`` array and gets the
``k`` robustness values back; ``evaluate`` raises :class:`StopSearch` once a counterexample has
been found or the budget is spent, which ends :meth:`Optimizer.minimize`. All randomness comes
from the ``seed`` (a :class:`numpy.random.SeedSequence`), so the same seed re-asks the same
points: that is what lets a campaign replay a run from its ledger.

A third party adds an optimizer by writing a class with ``minimize`` and passing its import
path (``--optimizer pkg.mod:Class``), or by adding it to :data:`OPTIMIZERS`.
"""

from __future__ import annotations

import ast
import dataclasses
import itertools
import math
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

import numpy as np

from edsr.errors import EdsrError, PluginError
from edsr.plugins import check_plugin_result, load_callable

from ..errors import InvalidCampaign

BatchEvaluate = Callable[[np.ndarray], np.ndarray]


class StopSearch(Exception):
    """Raised by the evaluator: falsified or budget spent. Optimizers let it propagate."""


class Optimizer(Protocol):
    """What the campaign needs from an optimizer."""

    def minimize(self, evaluate: BatchEvaluate, dim: int, *, budget: int,
                 seed: np.random.SeedSequence) -> None:
        """Call ``evaluate`` on unit-cube batches until it raises :class:`StopSearch`."""
        ...


def restarts(seed: np.random.SeedSequence) -> Iterator[np.random.SeedSequence]:
    """Endless child seeds of ``seed`` (like ``seed.spawn`` but without mutating it)."""
    for i in itertools.count():
        yield np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, i))


OPTIMIZERS: dict[str, str] = {
    "random": "falsification.optimizers.random_search:UniformRandom",
    "cmaes": "falsification.optimizers.cmaes:CmaEs",
    "de": "falsification.optimizers.scipy_de:DifferentialEvolution",
    "dual_annealing": "falsification.optimizers.scipy_da:DualAnnealing",
    "nelder_mead": "falsification.optimizers.nelder_mead:RestartNelderMead",
    "bandit": "falsification.optimizers.bandit:ConjunctBandit",
    "bandit_gp": "falsification.optimizers.bandit:GpBandit",
    "bandit_forest": "falsification.optimizers.bandit:ForestBandit",
}

#: What ``edsr falsify`` runs without ``--optimizer``: the best of the built-ins on
#: ``python -m benchmarks.falsification`` (docs/FALSIFICATION.md has the table).
DEFAULT_OPTIMIZER = "bandit_gp"


#: The most points an optimizer option may make it ask at once or first (a batch, population,
#: initial design, probes): 1e5 closed-loop runs are ~20 min of simulation at ~10 ms each, and
#: their unit points ~10 MB. Above it, sizes of 1e21 were internal errors (exit 3: numpy cannot
#: allocate them) or, for a CMA-ES population, a hang.
MAX_POINTS_AT_ONCE = 100_000
#: The largest CMA-ES initial step, in unit coordinates of the box: a step of 1 already spans
#: it, and near 1e308 the sampler's norm overflows (bandit's sigma0=1e308: cma's
#: ``assert np.isfinite(norm)``, exit 3, after a ledger was written).
SIGMA0_MAX = 1000.0


def option(default: Any, *, low: float | None = None, high: float | None = None,
           above: float | None = None, or_zero: bool = False,
           below: float | None = None) -> Any:
    """An optimizer's dataclass field with the values it accepts, checked for every
    ``--optimizer-option`` and ``[optimizer]`` value: ``low <= v <= high``, ``v > above``,
    ``v < below`` (each element of a tuple), and a float finite (``1e400`` is a Python literal
    for inf); ``or_zero``: 0 is accepted too (it means "the default")."""
    return dataclasses.field(default=default,
                             metadata={"range": (low, high, above, or_zero, below)})


def _in_range(value: Any, bounds: tuple[Any, ...]) -> bool:
    low, high, above, or_zero, below = bounds
    for v in value if isinstance(value, tuple) else (value,):
        if or_zero and v == 0:
            continue
        if isinstance(v, float) and not math.isfinite(v):
            return False
        if ((low is not None and v < low) or (high is not None and v > high)
                or (above is not None and not v > above)
                or (below is not None and not v < below)):
            return False
    return True


def _accepted(bounds: tuple[Any, ...], real: bool) -> str:
    """``bounds`` in words: ">= 1", "in [0, 1]", "> 0", "0 or >= 2"; ``real``: "finite and >
    0" (a float option)."""
    low, high, above, or_zero, below = bounds
    parts = []
    if low is not None and high is not None:
        parts.append(f"in [{low:g}, {high:g}]")
    elif low is not None and below is not None:
        parts.append(f"in [{low:g}, {below:g})")
    elif low is not None:
        parts.append(f">= {low:g}")
    elif high is not None:
        parts.append(f"<= {high:g}")
    if above is not None:
        parts.insert(0, f"> {above:g}")
    text = " and ".join(parts)
    if real:
        text = f"finite and {text}" if text else "finite"
    return f"0 (the default) or {text}" if or_zero else text


def get_optimizer(name: str, options: Sequence[tuple[str, str]] = (), *,
                  where: str = "--optimizer-option") -> Optimizer:
    """Instantiate a registered optimizer by name, or a class given as ``pkg.mod:Class``.

    ``options`` are ``(field, text)`` pairs (``--optimizer-option popsize=12``) for the
    class's dataclass fields; each text is parsed as a Python literal of the field's type.
    ``where`` names their origin in error messages (a space file's ``[optimizer]`` table).
    """
    path = OPTIMIZERS.get(name, name)
    if ":" not in path:
        label = "--optimizer" if where == "--optimizer-option" else f"{where} name ="
        raise InvalidCampaign(f"{label} {name!r} is unknown; use one of "
                              f"{', '.join(OPTIMIZERS)} or pkg.module:Class",
                              field="--optimizer" if where == "--optimizer-option"
                              else "optimizer.name")
    expected = "a class with a minimize(evaluate, dim, *, budget, seed) method"
    cls = load_callable(path, role="--optimizer", expected=expected)
    kwargs = _options(name, cls, options, where)
    try:
        opt: Optimizer = cls(**kwargs)
    except Exception as exc:  # a plug-in's constructor is broken: bad input, named
        if isinstance(exc, EdsrError) or name in OPTIMIZERS:  # ours: its own error, or a bug
            raise
        raise PluginError(f"--optimizer {path!r} raised {type(exc).__name__}: {exc} when "
                          f"constructed; expected {expected}", field="--optimizer") from None
    ok = callable(getattr(opt, "minimize", None))
    check_plugin_result(path, opt, ok, role="--optimizer", expected=expected)
    return opt


def option_literal(text: str) -> Any:
    """An option's text as a Python literal; ``inf``/``nan`` (no Python literals, but how a
    TOML table's non-finite floats arrive) as floats, for the range check to refuse by name;
    any other text as itself (``kernel=iso`` unquoted)."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, MemoryError, RecursionError):
        return float(text) if text.strip().lower().lstrip("+-") in ("inf", "nan") else text


def _options(name: str, cls: Any, options: Sequence[tuple[str, str]],
             where: str) -> dict[str, Any]:
    if not options:
        return {}
    fields = {f.name: f for f in dataclasses.fields(cls)} if dataclasses.is_dataclass(cls) else {}
    out: dict[str, Any] = {}
    for key, text in options:
        if key not in fields:
            raise InvalidCampaign(f"{where} {key}={text}: {name} has no option "
                                  f"{key!r}; its options are {', '.join(fields) or 'none'}",
                                  field=_field(where, key))
        default = fields[key].default
        value = option_literal(text)
        if isinstance(default, bool):
            ok = isinstance(value, bool)
        elif isinstance(default, int | float):
            ok, value = _number_as(value, default)
        elif isinstance(default, tuple):
            # as many entries as the default, each of its entries' type: (0.5, 'a'), () and
            # (0.5, 1.0, 1.5) for de's mutation ended in exit 3 or were silently cut
            ok = isinstance(value, tuple | list) and len(value) == len(default)
            if ok:
                pairs = [_number_as(v, d) if isinstance(d, int | float) else (True, v)
                         for v, d in zip(value, default, strict=True)]
                ok = all(good for good, _ in pairs)
                value = tuple(v for _, v in pairs)
        elif isinstance(default, str):  # a TOML number or date for a text option
            ok = isinstance(value, str)
        else:
            ok = True
        if not ok:
            raise InvalidCampaign(f"{where} {key}={text}: {name}'s {key} is a "
                                  f"{type(default).__name__} (default {default!r})",
                                  field=_field(where, key))
        bounds = fields[key].metadata.get("range")
        if bounds is not None and not _in_range(value, bounds):
            raise InvalidCampaign(f"{where} {key}={text}: {name}'s {key} must be "
                                  f"{_accepted(bounds, _real(default))} (default "
                                  f"{default!r})",
                                  field=_field(where, key))
        out[key] = value
    return out


def _number_as(value: Any, default: int | float) -> tuple[bool, Any]:
    """``(is it a number of the default's type, value as that type)``: an int is taken for a
    float option, a whole float for an int one; a bool is no number."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False, value
    try:
        if isinstance(default, float) or float(value).is_integer():
            value = type(default)(value)
    except OverflowError:  # an int beyond the largest float
        return False, value
    return isinstance(value, type(default)), value


def _real(default: Any) -> bool:
    """An option whose values are floats (or a tuple of them)."""
    first = default[0] if isinstance(default, tuple) and default else default
    return isinstance(first, float)


def _field(where: str, key: str) -> str:
    """The JSON error's field: the flag, or ``optimizer.KEY`` of a space file's table."""
    return where if where.startswith("--") else f"optimizer.{key}"
