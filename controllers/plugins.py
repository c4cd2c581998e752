"""Custom controllers: resolve a controller spec to a class, and check it fits.

Every command that takes a controller (``--controller``, ``--controllers``) accepts four
kinds of spec, tried in this order:

1. a registered name: ``smc1`` (``skidsteer list`` shows them);
2. an installed plug-in: a name in the ``skidsteer.controllers`` entry-point group, which
   a package declares in its ``pyproject.toml``::

       [project.entry-points."skidsteer.controllers"]
       my-law = "my_package.control:MyLaw"

3. a Python file and a class in it: ``path/to/file.py:ClassName``;
4. an importable module and a class in it: ``package.module:ClassName``.

A built-in name always wins over an entry point of the same name (the plug-in stays
reachable as ``module:Class``). The class must follow
:class:`controllers.base.Controller`: ``reset(spec, rng)`` and ``control(obs)``
methods, and optionally a ``Params`` pydantic model (then it is built as
``Cls(params)``, else as ``Cls()``). Every problem found while loading raises a
:class:`PluginError` (a :class:`~sandbox.world.errors.SandboxError`: the CLI prints it as one
line and exits with code 2) that names the spec and the problem.

>>> resolve_controller("feedforward").__name__
'Feedforward'
>>> controller_label("examples/my_controller.py:MyController")
'MyController'
"""

from __future__ import annotations

import difflib
import hashlib
import importlib
import importlib.util
import inspect
import re
import sys
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from types import ModuleType
from typing import Any

from pydantic import BaseModel

from controllers.registry import CONTROLLERS
from sandbox.world.errors import SandboxError

ENTRY_POINT_GROUP = "skidsteer.controllers"
"""The entry-point group installed packages use to offer controllers."""

_FILE_MODULE_PREFIX = "skidsteer_plugin_"
"""Prefix of the ``sys.modules`` name a controller file is imported under."""


class PluginError(SandboxError):
    """A controller spec cannot be loaded, or its class does not fit the interface."""


# ----------------------------------------------------------------------------- resolving


def resolve_controller(spec: str) -> type[Any]:
    """The controller class a spec names (module docstring: the four kinds of spec).

    Args:
        spec: a registered name, an entry-point name, ``file.py:Class`` or ``module:Class``.

    Returns:
        The class, checked against the interface by :func:`check_controller_class`.

    Raises:
        PluginError: the file, module or class is missing, importing it failed, or the
            class does not fit the interface.
        UnknownNameError: ``spec`` has no ``:`` and is neither registered nor installed;
            the message lists the known names with a "did you mean".
    """
    spec = spec.strip()
    if spec in CONTROLLERS:
        return CONTROLLERS.get(spec)
    source, cls_name = split_spec(spec)
    if not cls_name:
        plugins = installed_plugins()
        if spec in plugins:
            target = _load_entry_point(spec, plugins[spec])
        elif source.endswith(".py") or "/" in source or "\\" in source:
            raise PluginError(f"controller {spec!r}: name the class too, as {source}:ClassName")
        else:
            from sandbox.world.errors import UnknownNameError

            raise UnknownNameError("controller", spec, [*CONTROLLERS, *plugins])
    else:
        module = _import_source(spec, source)
        target = _class_from_module(spec, module, cls_name)
    check_controller_class(spec, target)
    return target


def split_spec(spec: str) -> tuple[str, str]:
    r"""Split ``source:ClassName`` at its last colon; ``(spec, "")`` without a class.

    A Windows drive letter (``C:\x\f.py``) is not taken for a separator.

    >>> split_spec("examples/my_controller.py:MyController")
    ('examples/my_controller.py', 'MyController')
    >>> split_spec("smc1")
    ('smc1', '')
    """
    source, sep, cls_name = spec.rpartition(":")
    if not sep or not source or re.search(r"[\\/]", cls_name):
        return spec, ""
    return source, cls_name


def is_file_spec(spec: str) -> bool:
    """Whether ``spec`` names a Python file (``file.py:Class``)."""
    source, cls_name = split_spec(spec)
    return bool(cls_name) and (source.endswith(".py") or "/" in source or "\\" in source)


def portable_spec(spec: str) -> str:
    """``spec`` with a file path made absolute, for worker processes in other folders.

    >>> portable_spec("smc1")
    'smc1'
    """
    if not is_file_spec(spec):
        return spec
    source, cls_name = split_spec(spec)
    return f"{Path(source).expanduser().resolve()}:{cls_name}"


def controller_label(spec: str) -> str:
    """A short, file-name-safe label for a spec: the class name for ``x:Class`` specs.

    >>> controller_label("smc1"), controller_label("my_pkg.laws:PurePursuit")
    ('smc1', 'PurePursuit')
    """
    _, cls_name = split_spec(spec)
    label = cls_name or spec
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", label)


def installed_plugins() -> dict[str, EntryPoint]:
    """The controllers installed packages offer: entry-point name to entry point.

    Raises:
        PluginError: two installed packages offer the same name.
    """
    found: dict[str, EntryPoint] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        other = found.get(ep.name)
        if other is not None and other.value != ep.value:
            raise PluginError(
                f"controller {ep.name!r}: offered by two installed packages "
                f"({other.value} and {ep.value}); use module:Class to choose"
            )
        found[ep.name] = ep
    return found


def describe_plugins() -> dict[str, str]:
    """Installed plug-in name to ``module:Class`` (for ``skidsteer list``), sorted."""
    plugins = installed_plugins()
    return {name: plugins[name].value for name in sorted(plugins) if name not in CONTROLLERS}


def _load_entry_point(spec: str, ep: EntryPoint) -> type[Any]:
    try:
        target: type[Any] = ep.load()
    except Exception as exc:
        raise PluginError(
            f"controller {spec!r}: loading entry point {ep.value!r} failed: "
            f"{type(exc).__name__}: {exc}"
        ) from None
    return target


def _import_source(spec: str, source: str) -> ModuleType:
    """Import the module of ``source``: a ``.py`` file, or a dotted module name."""
    if source.endswith(".py") or "/" in source or "\\" in source:
        return _import_file(spec, Path(source).expanduser())
    try:
        return importlib.import_module(source)
    except ModuleNotFoundError as exc:
        if exc.name is not None and (source == exc.name or source.startswith(exc.name + ".")):
            file = source.replace(".", "/") + ".py"
            hint = f"; did you mean {file}:{split_spec(spec)[1]}?" if Path(file).is_file() else ""
            raise PluginError(f"controller {spec!r}: no module named {exc.name!r}{hint}") from None
        raise PluginError(
            f"controller {spec!r}: importing {source!r} failed: {type(exc).__name__}: {exc}"
        ) from None
    except Exception as exc:
        raise PluginError(
            f"controller {spec!r}: importing {source!r} failed: {_describe(exc)}"
        ) from None


def _import_file(spec: str, path: Path) -> ModuleType:
    """Import a Python file once per process, under a name derived from its path.

    The module is put in ``sys.modules`` before it runs (as ``runpy`` and dataclasses
    need); a second spec naming the same file reuses it.
    """
    if not path.is_file():
        where = "is a folder, not a file" if path.is_dir() else "no such file"
        raise PluginError(f"controller {spec!r}: {where}: {str(path)!r}")
    resolved = path.resolve()
    digest = hashlib.sha1(str(resolved).encode("utf-8")).hexdigest()[:12]
    stem = re.sub(r"\W", "_", resolved.stem)
    name = f"{_FILE_MODULE_PREFIX}{stem}_{digest}"
    loaded = sys.modules.get(name)
    if loaded is not None:
        return loaded
    module_spec = importlib.util.spec_from_file_location(name, resolved)
    if module_spec is None or module_spec.loader is None:  # pragma: no cover - not .py
        raise PluginError(f"controller {spec!r}: cannot import {str(path)!r}")
    module = importlib.util.module_from_spec(module_spec)
    sys.modules[name] = module
    try:
        module_spec.loader.exec_module(module)
    except BaseException as exc:
        del sys.modules[name]
        if not isinstance(exc, Exception):
            raise
        raise PluginError(
            f"controller {spec!r}: importing {str(path)!r} failed: {_describe(exc)}"
        ) from None
    return module


def _describe(exc: BaseException) -> str:
    """An exception in one line, with the file and line of a syntax error."""
    if isinstance(exc, SyntaxError):
        return f"SyntaxError: {exc.msg} (line {exc.lineno})"
    return f"{type(exc).__name__}: {exc}"


def _class_from_module(spec: str, module: ModuleType, cls_name: str) -> type[Any]:
    target = getattr(module, cls_name, None)
    if target is not None:
        if not inspect.isclass(target):
            raise PluginError(
                f"controller {spec!r}: {cls_name!r} is a {type(target).__name__}, not a class"
            )
        return target
    where = getattr(module, "__file__", None) or module.__name__
    classes = sorted(
        n
        for n, v in vars(module).items()
        if inspect.isclass(v) and getattr(v, "__module__", None) == module.__name__
    )
    close = difflib.get_close_matches(cls_name, classes, n=1, cutoff=0.5)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    listing = (
        f" (classes defined there: {', '.join(classes)})" if classes else " (it defines no class)"
    )
    raise PluginError(
        f"controller {spec!r}: no class {cls_name!r} in {str(where)!r}{hint}{listing}"
    )


# ----------------------------------------------------------------------------- checking

_METHODS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("reset", ("spec", "rng")),
    ("control", ("obs",)),
)


def check_controller_class(spec: str, cls: object) -> None:
    """Check that ``cls`` fits :class:`controllers.base.Controller` before it is built.

    It must be a class with methods ``reset(spec, rng)`` and ``control(obs)`` that accept
    those arguments positionally, and its ``Params``, if it has one, must be a pydantic
    model whose every field has a default (a run builds it from the level's and the
    command line's parameters, so none may be required).

    Raises:
        PluginError: naming the controller and what does not fit.
    """
    if not inspect.isclass(cls):
        raise PluginError(f"controller {spec!r}: expected a class, got {type(cls).__name__}")
    name = cls.__name__
    missing = [m for m, _ in _METHODS if not callable(getattr(cls, m, None))]
    if missing:
        need = " and ".join(f"{m}({', '.join(args)})" for m, args in _METHODS if m in missing)
        raise PluginError(
            f"controller {spec!r}: class {name} has no {need} method "
            "(see controllers.base.Controller)"
        )
    for method, args in _METHODS:
        func = inspect.getattr_static(cls, method)
        bound_args: tuple[object, ...] = (None,) * len(args)
        if isinstance(func, staticmethod):
            func = func.__func__
        elif isinstance(func, classmethod):
            func = func.__func__
            bound_args = (cls, *bound_args)
        elif inspect.isfunction(func):
            bound_args = (None, *bound_args)
        else:
            continue  # a builtin or a callable object: nothing to inspect
        try:
            inspect.signature(func).bind(*bound_args)
        except TypeError:
            raise PluginError(
                f"controller {spec!r}: {name}.{method} must accept ({', '.join(args)}), "
                f"but its signature is {method}{inspect.signature(func)}"
            ) from None
        except ValueError:  # pragma: no cover - no signature available
            continue
    params = getattr(cls, "Params", None)
    if params is None:
        return
    if not (inspect.isclass(params) and issubclass(params, BaseModel)):
        raise PluginError(
            f"controller {spec!r}: {name}.Params must be a pydantic model "
            "(subclass controllers.base.Params), got "
            f"{params!r}"
        )
    required = [f for f, info in params.model_fields.items() if info.is_required()]
    if required:
        raise PluginError(
            f"controller {spec!r}: {name}.Params field(s) {', '.join(map(repr, required))} "
            "have no default; every parameter needs one"
        )
