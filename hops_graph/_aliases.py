"""The module paths of the flat 0.1 layout that the README named, kept importable after the split.

Before the layers (issue 11) the README pointed at ``hops_graph.bending.bend_trajectory``,
``hops_graph.capture.read_capture`` and ``hops_graph.metrics``. Scripts written against those
paths keep working: importing an old path gives the module at its new home (the very same module
object, so ``hops_graph.bending is hops_graph.reference.bending``) and warns once with a
:class:`DeprecationWarning` that names the new path. Nothing is loaded before it is imported.
"""
from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings

#: Old module path (below ``hops_graph``) -> its home now.
OLD_PATHS: dict[str, str] = {
    "bending": "reference.bending",
    "capture": "core.capture",
    "metrics": "evaluation.metrics",
}


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, target: str):
        self.target = target

    def create_module(self, spec):
        module = importlib.import_module(self.target)
        self._own = (module.__spec__, module.__loader__)  # the import system overwrites them
        return module

    def exec_module(self, module):  # already executed at its home: give it back its own spec
        module.__spec__, module.__loader__ = self._own


class _AliasFinder(importlib.abc.MetaPathFinder):
    def __init__(self, package: str):
        self.package = package

    def find_spec(self, fullname, path=None, target=None):
        prefix = self.package + "."
        if not fullname.startswith(prefix) or fullname[len(prefix):] not in OLD_PATHS:
            return None
        new = prefix + OLD_PATHS[fullname[len(prefix):]]
        warnings.warn(f"{fullname} moved to {new}; the old path will go in a later release",
                      DeprecationWarning, stacklevel=3)
        return importlib.machinery.ModuleSpec(fullname, _AliasLoader(new))


def install(package: str) -> None:
    """Put the finder of ``package``'s old paths on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _AliasFinder) and f.package == package for f in sys.meta_path):
        sys.meta_path.append(_AliasFinder(package))
