"""Diagnosis of a graph solve's noise models and calibration (``hops-graph diagnose``, issue 13).

:func:`diagnose_folder` re-creates the final factor graph of a result folder, computes per factor
family the whitened residuals' statistics (:mod:`.residuals`, :mod:`.redundancy`), judges them
(:mod:`.verdict`), reports the calibration's marginal sigmas (:mod:`.calibration`) and, with
``gt/``, the NEES of head and object poses (:mod:`.nees`); :mod:`.plots` draws the figures and
:mod:`.report` writes ``diagnosis.json`` and the one-screen summary.
"""
from __future__ import annotations

from .run import diagnose_folder

__all__ = ["diagnose_folder"]
