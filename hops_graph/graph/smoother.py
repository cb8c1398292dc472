"""A fixed-lag smoother over GTSAM factors, the engine of the ``graph-window`` solver
(:mod:`hops_graph.graph.window`).

The window is solved by the Python-driven Levenberg-Marquardt of :mod:`hops_graph.graph.lm`; the
variables older than the lag (and no longer reached by a factor still to come) are then
marginalized: the factors on them are linearized at the current estimate, the variables
eliminated, and what remains on the separator stays in the window as
``gtsam.LinearContainerFactor`` (first-estimate Jacobians). The equivalent of
``gtsam.IncrementalFixedLagSmoother``, whose 4.3.0 wheel fails on this graph (see
:mod:`hops_graph.graph.window`).
"""
from __future__ import annotations

import time

import numpy as np

from .keys import read as read_key
from .lm import LMConfig, levenberg_marquardt


class FixedLagSmoother:
    """A fixed-lag smoother over GTSAM factors: Levenberg-Marquardt on the window, marginalization
    into linear container factors. ``last_use``: for each key, the time of the last factor that
    will reach it (a key is kept, however old, until then)."""

    def __init__(self, lag_s: float, lm: LMConfig, last_use: dict[int, float]):
        import gtsam

        self.lag = float(lag_s)
        self.lm = lm
        self.last_use = last_use
        self.values = gtsam.Values()
        self.factors: dict[int, object] = {}
        self.key_factors: dict[int, set[int]] = {}
        self.stamp: dict[int, float] = {}
        self.final: dict[int, object] = {}
        self._next = 0
        self.update_times: list[float] = []
        self.iterations = 0

    def _add_factor(self, f) -> None:
        fid = self._next
        self._next += 1
        self.factors[fid] = f
        for key in f.keys():
            self.key_factors.setdefault(int(key), set()).add(fid)

    def add(self, factors, values: dict[int, object], t: float) -> list[int]:
        """Insert new variables and factors at time ``t``; returns the factors' ids."""
        for key, v in values.items():
            self.values.insert(key, v)
        ids = []
        for f in factors:
            ids.append(self._next)
            self._add_factor(f)
            for key in f.keys():
                self.stamp[int(key)] = t
        return ids

    def remove(self, ids) -> None:
        """Drop factors (by id) that are still in the window."""
        for i in ids:
            f = self.factors.pop(i, None)
            if f is not None:
                for key in f.keys():
                    self.key_factors.get(int(key), set()).discard(i)

    def estimate(self, key: int):
        return self.final[key] if key in self.final else read_key(self.values, key)

    def update(self, t: float, marginalize: bool = True, lm: LMConfig | None = None) -> list[int]:
        """Solve the window (with ``lm``, default the smoother's), then marginalize what is older
        than ``t - lag`` and no longer reached (unless ``marginalize`` is false); returns the
        marginalized keys."""
        import gtsam

        t0 = time.perf_counter()
        graph = gtsam.NonlinearFactorGraph()
        for f in self.factors.values():
            graph.add(f)
        res = levenberg_marquardt(graph, self.values, lm or self.lm)
        self.values = res.values
        self.iterations += res.iterations
        old = [k for k, ts in self.stamp.items() if ts < t - self.lag and self.last_use.get(k, -np.inf) < t] \
            if marginalize else []
        if old:
            self._marginalize(old)
        self.update_times.append(time.perf_counter() - t0)
        return old

    def covariances(self, keys: list[int]) -> list[np.ndarray] | None:
        """Marginal covariances of ``keys`` in the window (None if the window is not determined)."""
        import gtsam

        graph = gtsam.NonlinearFactorGraph()
        for f in self.factors.values():
            graph.add(f)
        try:
            m = gtsam.Marginals(graph, self.values)
            return [np.asarray(m.marginalCovariance(k)) for k in keys]
        except RuntimeError:
            return None

    def flush(self) -> None:
        import gtsam

        graph = gtsam.NonlinearFactorGraph()
        for f in self.factors.values():
            graph.add(f)
        self.values = levenberg_marquardt(graph, self.values, self.lm).values

    def _marginalize(self, keys: list[int]) -> None:
        import gtsam

        ids = set().union(*(self.key_factors.get(k, set()) for k in keys))
        sub = gtsam.NonlinearFactorGraph()
        for i in ids:
            sub.add(self.factors[i])
        for k in keys:
            self.final[k] = read_key(self.values, k)
        if ids:
            lin = sub.linearize(self.values)
            order = gtsam.Ordering()
            for k in keys:
                if self.key_factors.get(k):
                    order.push_back(k)
            _, rest = lin.eliminatePartialSequential(order)
        for i in ids:
            for key in self.factors[i].keys():
                self.key_factors[int(key)].discard(i)
            del self.factors[i]
        for k in keys:
            self.values.erase(k)
            self.stamp.pop(k, None)
            self.key_factors.pop(k, None)
        if ids:
            for j in range(rest.size()):
                f = rest.at(j)
                if f is None or len(f.keys()) == 0:
                    continue
                lp = gtsam.Values()
                for key in f.keys():
                    lp.insert(int(key), read_key(self.values, int(key)))
                self._add_factor(gtsam.LinearContainerFactor(f, lp))
