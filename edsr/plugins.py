"""Import-path plug-ins: the one loader behind every registry of ``"module:attribute"`` strings.

QP backends, controllers, optimizers, objectives and space builders are registered as
import paths and imported only when used (STYLE.md, rule 4); each registry keeps its own error
message and calls :func:`load_object`. A reference typed by a user goes through
:func:`load_reference`, whose error names it and says whose fault a failure is (a module or
attribute that does not exist, or a plug-in module that does not import), and
:func:`load_callable`, which also checks that it is callable with the arguments the registry
will pass, and :func:`check_plugin_result` checks what it returned: a reference of the wrong
kind (``--optimizer os:getcwd``) is bad input, named with what was expected, never a crash in
the middle of a run.

Example
-------
>>> load_object("math:pi")
3.141592653589793
>>> load_callable("os:getcwd", role="builder", expected="f(x, sc)", args=2)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
edsr.errors.PluginError: builder 'os:getcwd' is a function (), which cannot be called with 2 ...
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable
from typing import Any

from .errors import PluginError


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


def describe(obj: Any) -> str:
    """A short phrase for what ``obj`` is: ``a function ()``, ``a str ('/tmp')``, ..."""
    if inspect.isclass(obj):
        return f"a class {obj.__qualname__}"
    if inspect.isroutine(obj):
        try:
            sig = str(inspect.signature(obj))
        except (TypeError, ValueError):
            sig = "(...)"
        return f"a function {sig}"
    if inspect.ismodule(obj):
        return f"a module {obj.__name__}"
    return f"a {type(obj).__name__} ({obj!r:.40})"


def load_reference(path: str, *, role: str, expected: str) -> Any:
    """The object a user's ``"package.module:attribute"`` names, or a :class:`PluginError`
    that names ``path`` and says whose fault the failure is.

    The reference's fault: it is not of that form, no module of that name exists, or the
    module has no such attribute ("cannot be imported: ..., check the module path"). The
    plug-in's fault: its module was found but did not import, because it raised (a
    SyntaxError, any exception, ``sys.exit``) or imports a module that is not installed
    ("... a fault of the plug-in, not of the reference").

    Raises
    ------
    PluginError
        ``field`` is ``role``.
    """
    module, sep, attr = path.partition(":")
    if not (sep and module and attr):
        raise PluginError(f"{role} {path!r} is not of the form package.module:attribute "
                          f"(expected {expected})", field=role)
    try:
        obj: Any = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        missing = exc.name or ""
        if missing and (module == missing or module.startswith(missing + ".")):
            raise PluginError(f"{role} {path!r} cannot be imported: there is no module "
                              f"{module!r} ({exc}); check the module path (expected "
                              f"{expected})", field=role) from None
        raise PluginError(f"{role} {path!r}: its module {module!r} imports {missing!r}, which is "
                          f"not installed; a fault of the plug-in, not of the reference: "
                          f"install {missing or 'it'} or fix {module}", field=role) from None
    except (Exception, SystemExit) as exc:  # the plug-in's module ran and failed
        raise PluginError(f"{role} {path!r}: its module {module!r} raised "
                          f"{type(exc).__name__}: {exc} while being imported; a fault of the "
                          f"plug-in, not of the reference: fix {module}", field=role) from None
    parts = attr.split(".")
    for i, part in enumerate(parts):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            owner = f"module {module!r}" if i == 0 else repr(f"{module}:{'.'.join(parts[:i])}")
            raise PluginError(f"{role} {path!r} cannot be imported: {owner} has no attribute "
                              f"{part!r}; check the attribute name (expected {expected})",
                              field=role) from None
        except Exception as exc:  # a module __getattr__ or a property that raised
            raise PluginError(f"{role} {path!r}: reading {part!r} raised "
                              f"{type(exc).__name__}: {exc}; a fault of the plug-in, not of the "
                              "reference", field=role) from None
    return obj


def load_callable(path: str, *, role: str, expected: str, args: int = 0,
                  kwargs: tuple[str, ...] = ()) -> Callable[..., Any]:
    """Load ``path`` and check it can be called with ``args`` positional and ``kwargs`` keyword
    arguments (when its signature can be read).

    Parameters
    ----------
    path
        ``package.module:attribute``.
    role
        How the user gave it, for messages: ``--optimizer``, ``builder``.
    expected
        What it must be, for messages: ``a class with a minimize(...) method``.

    Raises
    ------
    PluginError
        It cannot be imported, is not callable, or does not take those arguments; the message
        names ``path`` and ``expected``, ``field`` is ``role``.
    """
    obj = load_reference(path, role=role, expected=expected)
    if not callable(obj):
        raise PluginError(f"{role} {path!r} is {describe(obj)}, which is not callable; "
                          f"expected {expected}", field=role)
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):  # some builtins have none: nothing more to check
        return obj
    try:
        sig.bind(*([None] * args), **dict.fromkeys(kwargs))
    except TypeError:
        how = f"{args} positional argument{'s' if args != 1 else ''}"
        if kwargs:
            how += f" and keyword argument(s) {', '.join(kwargs)}"
        raise PluginError(f"{role} {path!r} is {describe(obj)}, which cannot be called with "
                          f"{how}; expected {expected}", field=role) from None
    return obj


def check_plugin_result(path: str, result: Any, ok: bool, *, role: str, expected: str) -> Any:
    """``result`` when ``ok``; else a :class:`PluginError` saying what ``path`` returned."""
    if not ok:
        raise PluginError(f"{role} {path!r} returned {describe(result)}; expected {expected}",
                          field=role)
    return result
