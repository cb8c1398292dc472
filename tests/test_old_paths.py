"""The module paths of the 0.1 layout that the README named still import, as their new homes."""
import importlib
import inspect
import subprocess
import sys
import warnings

import numpy as np
import pytest

from hops_graph._aliases import OLD_PATHS


@pytest.mark.parametrize("old,new", sorted(OLD_PATHS.items()))
def test_old_path_is_the_new_module(old, new):
    sys.modules.pop(f"hops_graph.{old}", None)  # so that the import (and its warning) happens here
    with pytest.warns(DeprecationWarning, match=f"hops_graph.{old} moved to hops_graph.{new}"):
        mod = importlib.import_module(f"hops_graph.{old}")
    home = importlib.import_module(f"hops_graph.{new}")
    assert mod is home
    assert home.__spec__.name == f"hops_graph.{new}"  # the home keeps its own spec
    importlib.reload(home)


def test_bend_trajectory_from_the_old_path_same_signature_and_numbers():
    with warnings.catch_warnings():  # warned on first import only (an earlier test may have done it)
        warnings.simplefilter("ignore", DeprecationWarning)
        from hops_graph.bending import bend_trajectory as old
    from hops_graph.reference.bending import bend_trajectory as new

    assert inspect.signature(old) == inspect.signature(new)
    pts = np.c_[np.linspace(0, 2, 40), np.zeros(40)]
    ctrl = np.full((40, 2), np.nan)
    ctrl[-1] = [2.0, 0.3]
    a = old(pts, ctrl, mode="converged")
    b = new(pts, ctrl, mode="converged")
    np.testing.assert_array_equal(a, b)


def test_unknown_submodule_still_fails_and_nothing_loads_early():
    code = ("import sys, hops_graph\n"
            "assert 'hops_graph.reference.bending' not in sys.modules\n"
            "try:\n    import hops_graph.no_such_module\nexcept ModuleNotFoundError:\n    print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "ok"
