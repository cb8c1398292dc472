"""``hops-graph diagnose RESULT``: re-create the graph solver's final graph for a result folder,
judge its noise models and calibration, write ``diagnosis.json``, ``summary.txt`` and the PNGs.

The final factors and values are re-created by solving the capture again with the result's saved
``config.toml`` (the graph solver is deterministic: same capture, same config, same solution);
the re-solved head trajectory is compared with the saved one and a difference is reported.
"""
from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from ..errors import CaptureError
from .calibration import calibration_diagnosis
from .nees import head_and_object_nees
from .report import Diagnosis, families_diagnosis, summary_text
from .residuals import family_residuals

log = logging.getLogger(__name__)

REPRODUCED_M = 1e-6  # the re-solve reproduces the result when heads agree within this, m


def _stats_file(result: Path) -> dict:
    if not result.is_dir():
        raise CaptureError(result, "no such result folder" if not result.exists() else "is not a folder")
    f = result / "stats.json"
    if not f.is_file():
        raise CaptureError(f, "is missing: not a result folder written by hops-graph run")
    try:
        d = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError, RecursionError) as e:
        raise CaptureError(f, f"is not readable JSON ({type(e).__name__})") from None
    if not isinstance(d, dict) or not isinstance(d.get("stats", {}), dict):
        raise CaptureError(f, "is not a hops-graph stats file (no 'stats' object)")
    if d.get("solver") != "graph":
        raise CaptureError(f, f"the result was solved by '{d.get('solver')}'; diagnose needs a result of the "
                              "graph solver (hops-graph run CAPTURE --solver graph)", key="solver")
    return d


def load_inputs(result: str | Path, capture: str | Path | None = None):
    """The saved result, the capture it was solved on, its resolved graph config and its stats.json;
    every fault is one :class:`CaptureError` naming the file."""
    from ..core.capture import read_capture
    from ..pipeline import check_same_capture, resolve_solver_config
    from ..result import read_result

    root = Path(result)
    stats = _stats_file(root)
    cfg_file = root / "config.toml"
    if not cfg_file.is_file():
        raise CaptureError(cfg_file, "is missing: the result's config is needed to re-create its graph")
    res = read_result(root)
    if capture is None:
        if res.capture_path is None:
            raise CaptureError(root / "stats.json", "names no capture; pass --capture", key="capture_path")
        capture = res.capture_path
    cap_path = Path(capture)
    if not cap_path.is_dir():
        raise CaptureError(cap_path, "no such capture folder (the one the result was solved on); pass --capture")
    cap = read_capture(cap_path)
    check_same_capture(res, cap, cap_path)
    cfg = resolve_solver_config("graph", cfg_file)
    return res, cap, cfg, stats


def solve_again(cap, cfg) -> tuple[dict, object]:
    """Solve the capture with the graph solver, keeping the final problem, factors and values."""
    from ..graph.batch import solve_graph

    keep: dict = {}
    out = solve_graph(cap, cfg, keep)
    return keep, out


def analyse(keep: dict, saved, stats: dict, result: str, capture: str):
    """The diagnosis of the final graph in ``keep``; and the per-family residuals (for the plots)."""
    import gtsam

    from ..graph.batch import whole_graph

    p, factors, values = keep["problem"], keep["factors"], keep["values"]
    marg = gtsam.Marginals(whole_graph(factors), values)
    fams = family_residuals(factors, values, marg)
    fam_diag, flags, small = families_diagnosis(fams)
    motion = ((stats.get("stats") or {}).get("registration") or {}).get("motion")
    calib = calibration_diagnosis(p, values, marg, motion)
    nees = head_and_object_nees(p, values, marg)
    diff = float("nan")
    if saved is not None and keep.get("solved") is not None:
        a, b = saved.T_world_head, keep["solved"].T_world_head
        diff = float(np.abs(a[:, :3, 3] - b[:, :3, 3]).max()) if a.shape == b.shape else float("inf")
    d = Diagnosis(result, capture, bool(diff <= REPRODUCED_M) if np.isfinite(diff) else saved is None,
                  diff, fam_diag, calib, nees, flags, small)
    return d, fams


def owns(folder: Path) -> bool:
    """A diagnosis folder of ours: our ``diagnosis.json`` and nothing but our files (the rule
    lives in :func:`hops_graph.outputs.foreign_entry`, which also lets ``run --force`` replace a
    result folder holding one)."""
    from ..outputs import foreign_entry

    return foreign_entry(folder, "diagnosis") is None


def write_diagnosis(d: Diagnosis, fams, contacts, dest: Path, plots: bool = True) -> Path:
    """Write the folder atomically (a staged sibling swapped in whole)."""
    from ..outputs import staged_dir
    from .plots import write_plots

    with staged_dir(dest) as tmp:
        if plots:
            d.files = write_plots(fams, contacts, tmp)
        d.files = ["diagnosis.json", "summary.txt", *d.files]
        (tmp / "diagnosis.json").write_text(json.dumps(d.to_dict(), indent=2, allow_nan=False), encoding="utf-8")
        (tmp / "summary.txt").write_text(summary_text(d) + "\n", encoding="utf-8")
    return dest


def diagnose_folder(result: str | Path, capture: str | Path | None = None, out: str | Path | None = None,
                    force: bool = False, plots: bool = True) -> tuple[Diagnosis, Path]:
    """``hops-graph diagnose``: check the inputs and ``out`` (default ``RESULT/diagnosis``) before any
    work, re-solve, diagnose, write. Returns the diagnosis and the folder written."""
    from ..outputs import claim_output

    dest = Path(out) if out is not None else Path(result) / "diagnosis"
    saved, cap, cfg, stats = load_inputs(result, capture)
    cap_path = capture if capture is not None else saved.capture_path
    claim_output(dest, "diagnosis", force=force, inputs=[result, cap_path], ours=owns)
    keep, solved = solve_again(cap, cfg)
    keep["solved"] = solved
    d, fams = analyse(keep, saved, stats, str(result), str(cap_path))
    if not d.reproduced:
        log.warning("the re-solve differs from the saved result by up to %.3g m", d.reproduction_max_m)
    write_diagnosis(d, fams, cap.contacts, dest, plots=plots)
    return d, dest
