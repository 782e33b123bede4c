"""Stand-ins inside the worker: inert plotting modules, Jupyter's builtins, the import
blocker.

Guards three things: a notebook pays nothing for its plotting imports (matplotlib,
IPython and ``assignments.plotting`` become objects that accept every call and do
nothing, so plot cells cost no time and draw no windows), and the grader's own
packages cannot be imported even if they were on the path (a second fence; the
first is that the sandbox does not mount them); and what a Jupyter kernel gives every
cell without an import (:data:`JUPYTER_BUILTINS`: ``display``, and ``get_ipython``,
which the cells' ``%magic`` and ``!shell`` lines call once read as IPython reads
them) exists, inert.
"""

from __future__ import annotations

import importlib.machinery
import types

INERT_MODULES = ("matplotlib", "seaborn", "IPython", "ipywidgets", "plotly", "assignments.plotting")


class _Inert:
    """Accepts any attribute access, call, index or iteration, and does nothing."""

    def __init__(self, name: str = "inert"):
        object.__setattr__(self, "_name", name)

    def __getattr__(self, name: str):
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return _Inert(f"{self._name}.{name}")

    def __setattr__(self, name, value) -> None:
        pass

    def __call__(self, *args, **kwargs):
        return _Inert(f"{self._name}()")

    def __getitem__(self, key):
        return _Inert(f"{self._name}[]")

    def __setitem__(self, key, value) -> None:
        pass

    def __iter__(self):
        return iter((_Inert(self._name), _Inert(self._name)))

    def __len__(self) -> int:
        return 0

    def __bool__(self) -> bool:
        return False

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> bool:
        return False

    def __repr__(self) -> str:
        return f"<inert {self._name}>"


class _InertModule(types.ModuleType):
    def __getattr__(self, name: str):
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return _Inert(f"{self.__name__}.{name}")


class _InertFinder:
    """Meta-path finder giving :class:`_InertModule` for :data:`INERT_MODULES`."""

    def find_spec(self, name, path=None, target=None):
        if any(name == m or name.startswith(m + ".") for m in INERT_MODULES):
            return importlib.machinery.ModuleSpec(name, self, is_package=True)
        return None

    def create_module(self, spec):
        module = _InertModule(spec.name)
        module.__path__ = []
        return module

    def exec_module(self, module) -> None:
        pass


class _Blocker:
    """Meta-path finder refusing the grader's own packages (a second fence, not the first)."""

    BLOCKED = ("solutions", "grader")

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in self.BLOCKED:
            raise ModuleNotFoundError(f"No module named {name!r}")
        return None


def display(*objs, **kwargs) -> None:
    """Jupyter's ``display``: shows nothing here (the worker has no front end)."""
    return None


def get_ipython() -> _Inert:
    """An inert shell: ``get_ipython().run_line_magic(...)``, ``.system(...)``,
    ``.getoutput(...)`` accept every call and do nothing."""
    return _Inert("get_ipython()")


#: the names a Jupyter kernel defines in every notebook's namespace
JUPYTER_BUILTINS = {"display": display, "get_ipython": get_ipython}
