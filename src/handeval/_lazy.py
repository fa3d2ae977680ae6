"""Lazy re-exports: a package's public names import their module on first use.

``import handeval`` (and so every ``handeval`` command, before it parses its
arguments) then costs only what it uses; MuJoCo, SciPy, xarray, matplotlib
and plotly load when a name that needs them is first read. A package uses it
as::

    __getattr__, __dir__ = lazy_exports(__name__, {"force_field": "handeval.field"}, globals())

and lists the same names under ``if TYPE_CHECKING:`` as plain imports, for
type checkers (``tests/test_lazy_exports.py`` checks the two lists agree).
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Mapping


def lazy_exports(
    package: str, exports: Mapping[str, str], namespace: dict[str, Any]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """Module ``__getattr__`` and ``__dir__`` functions for lazy public names.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : mapping of str to str
        Public name -> the module that defines it under the same name.
    namespace : dict
        The package's ``globals()``: a name, once imported, is stored there,
        so later reads cost nothing.

    Returns
    -------
    getattr, dir : callables
        To assign to the package's ``__getattr__`` and ``__dir__``. A name
        that is neither exported nor a submodule raises :class:`AttributeError`;
        a submodule (``handeval.region``) is imported on first read.
    """

    def __getattr__(name: str) -> Any:
        module_name = exports.get(name)
        if module_name is not None:
            value = getattr(importlib.import_module(module_name), name)
            namespace[name] = value
            return value
        if not name.startswith("_"):
            try:
                return importlib.import_module(f"{package}.{name}")
            except ModuleNotFoundError as error:
                if error.name != f"{package}.{name}":
                    raise
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(exports))

    return __getattr__, __dir__
