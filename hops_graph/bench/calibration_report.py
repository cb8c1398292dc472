"""The summary and the markdown table of the calibration benchmark
(:mod:`hops_graph.bench.calibration`, ``tools/bench_calibration.py``).

The targets are issue 12's: the time offset within half a camera frame on at least 95 % of the
captures whose motion excites it (the offset estimator is confident), X^IC's rotation within
1 deg and its translation within 2 cm on the components the hand-eye fit reports observable. Both
methods are scored on the same captures and the same components: the paper's registration
reports no observability, so its X^IC is measured on the directions the motion method found
observable on that capture. The X^IC target counts as met at the offset's bar (95 % of the
captures with at least one observable direction).
"""
from __future__ import annotations

import numpy as np

METHODS: tuple[str, ...] = ("paper", "motion")
#: Targets: offset error in camera frames, X^IC rotation (deg) and translation (m) on the
#: observable components, and the share of captures that must meet them.
OFFSET_TOL_FRAMES = 0.5
ROT_TOL_DEG = 1.0
TRANS_TOL_M = 0.02
TARGET_SHARE = 0.95


def _stats(values: list[float], tol: float | None = None) -> dict:
    """n, median, 95th percentile and max of ``values`` (abs), and the share within ``tol``."""
    v = np.abs(np.asarray(values, float))
    if not len(v):
        return {"n": 0}
    out = {"n": int(len(v)), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)), "max": float(v.max())}
    if tol is not None:
        out["share_within"] = float(np.mean(v <= tol))
    return out


def method_summary(rows: list[dict], m: str) -> dict:
    """The measures of method ``m`` over ``rows`` (module docstring)."""
    ok = [r for r in rows if f"{m}_offset_err_frames" in r]
    exc = [r for r in ok if r.get("excited")]
    obs = [r for r in ok if r.get(f"{m}_rot_err_obs_deg") is not None]
    both = [r[f"{m}_rot_err_obs_deg"] <= ROT_TOL_DEG and r[f"{m}_trans_err_obs_m"] <= TRANS_TOL_M for r in obs]
    s = {"n": len(ok), "failed": len(rows) - len(ok),
         "offset_excited_frames": _stats([r[f"{m}_offset_err_frames"] for r in exc], OFFSET_TOL_FRAMES),
         "offset_all_frames": _stats([r[f"{m}_offset_err_frames"] for r in ok], OFFSET_TOL_FRAMES),
         "offset_excited_within_1_frame": _stats([r[f"{m}_offset_err_frames"] for r in exc], 1.0).get("share_within"),
         "rot_obs_deg": _stats([r[f"{m}_rot_err_obs_deg"] for r in obs], ROT_TOL_DEG),
         "trans_obs_m": _stats([r[f"{m}_trans_err_obs_m"] for r in obs], TRANS_TOL_M),
         "xic_obs_share_within": float(np.mean(both)) if both else None,
         "rot_all_deg": _stats([r[f"{m}_rot_err_deg"] for r in ok], ROT_TOL_DEG),
         "trans_all_m": _stats([r[f"{m}_trans_err_m"] for r in ok], TRANS_TOL_M),
         "runtime_s_median": float(np.median([r[f"{m}_runtime_s"] for r in ok])) if ok else None}
    s["offset_target_met"] = bool(s["offset_excited_frames"].get("share_within", 0.0) >= TARGET_SHARE)
    s["xic_target_met"] = bool((s["xic_obs_share_within"] or 0.0) >= TARGET_SHARE)
    return s


def summarize(rows: list[dict]) -> dict:
    """Per method its :func:`method_summary`, and the counts the shares rest on."""
    n_obs = [sum(r["observable"]) for r in rows if r.get("observable") is not None]
    return {"n_captures": len(rows), "n_excited": sum(bool(r.get("excited")) for r in rows),
            "n_with_observable": sum(k > 0 for k in n_obs),
            "observable_directions_mean": float(np.mean(n_obs)) if n_obs else 0.0,
            "methods": {m: method_summary(rows, m) for m in METHODS}}


def _f(v, fmt: str = ".2f", scale: float = 1.0) -> str:
    return "-" if v is None else format(v * scale, fmt)


def _pct(v) -> str:
    return "-" if v is None else f"{100 * v:.0f} %"


def _headline(summary: dict) -> list[str]:
    lines = ["| method | offset within 1/2 frame (excited) | within 1 frame (excited) | offset err median / p95 "
             "(frames, excited) | offset within 1/2 frame (all) | X^IC within 1 deg / 2 cm / both (observable) | "
             "rot err obs median / p95 "
             "(deg) | trans err obs median / p95 (cm) | rot / trans err all components, median (deg / cm) | "
             "failed |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for m, s in summary["methods"].items():
        oe, oa, ro, to = s["offset_excited_frames"], s["offset_all_frames"], s["rot_obs_deg"], s["trans_obs_m"]
        lines.append(
            f"| {m} | {_pct(oe.get('share_within'))} of {oe['n']} | {_pct(s['offset_excited_within_1_frame'])} | "
            f"{_f(oe.get('median'))} / {_f(oe.get('p95'))} | {_pct(oa.get('share_within'))} of {oa['n']} | "
            f"{_pct(ro.get('share_within'))} / {_pct(to.get('share_within'))} / {_pct(s['xic_obs_share_within'])} "
            f"of {ro['n']} | "
            f"{_f(ro.get('median'))} / {_f(ro.get('p95'))} | {_f(to.get('median'), '.1f', 100)} / "
            f"{_f(to.get('p95'), '.1f', 100)} | {_f(s['rot_all_deg'].get('median'))} / "
            f"{_f(s['trans_all_m'].get('median'), '.1f', 100)} | {s['failed']} |")
    return lines


def _row_line(r: dict) -> str:
    def m(k, fmt=".2f", scale=1.0):
        return " / ".join(_f(r.get(f"{x}_{k}"), fmt, scale) for x in METHODS)

    obs = "".join("x" if o else "." for o in r["observable"]) if r.get("observable") is not None else "-"
    exc = f"{'yes' if r.get('excited') else 'no'} ({_f(r.get('offset_sigma_frames'))})" if "excited" in r else "-"
    return (f"| {r['capture']} | {r['duration_s']:.0f} | {r['true_offset_s']:+.3f} | "
            f"{100 * r['true_mount_translation_m']:.1f} / {r['true_mount_rotation_deg']:.1f} | "
            f"{100 * r['pos_sigma_m']:.1f} / {r['rot_sigma_deg']:.1f} / {100 * r['outlier_rate']:.0f} / "
            f"{r['drift_factor']:.1f} | {exc} | {m('offset_err_frames', '+.2f')} | {obs} | "
            f"{m('rot_err_obs_deg')} | {m('trans_err_obs_m', '.1f', 100)} | {m('rot_err_deg')} | "
            f"{m('trans_err_m', '.1f', 100)} |")


def calibration_table(rows: list[dict], summary: dict, head: dict) -> list[str]:
    """The markdown: title, command, machine and date, the planted ranges, the headline per
    method, then one line per capture. ``head`` holds ``command``, ``machine``, ``date``,
    ``ranges`` and ``motion_source``."""
    rg = head["ranges"]
    lines = ["# Calibration: the paper's registration beside the motion-based one (issue 12)", "",
             f"Command: `{head['command']}`; machine `{head['machine']}`, {head['date']}; "
             f"{summary['n_captures']} simulated captures, registration only (no solve). Motion method from "
             f"`{head['motion_source']}`.", "",
             f"Planted per capture (seeded): duration {rg['duration_s'][0]:g}-{rg['duration_s'][1]:g} s, time offset "
             f"{rg['time_offset_s'][0]:g} to {rg['time_offset_s'][1]:g} s, X^IC translation up to "
             f"{100 * rg['mount_translation_norm_m'][1]:g} cm and rotation (pitch +-{rg['mount_pitch_deg'][1]:g} deg "
             f"and a jitter of std up to {rg['mount_jitter_deg'][1]:g} deg per axis); issue 13's sensor ranges: "
             f"camera noise {100 * rg['pos_sigma_m'][0]:g}-{100 * rg['pos_sigma_m'][1]:g} cm and "
             f"{rg['rot_sigma_deg'][0]:g}-{rg['rot_sigma_deg'][1]:g} deg, high-confidence outliers "
             f"{100 * rg['outlier_rate'][0]:g}-{100 * rg['outlier_rate'][1]:g} %, IMU drift "
             f"x{rg['drift_factor'][0]:g}-x{rg['drift_factor'][1]:g}; camera 30 Hz (half a frame 16.7 ms).", "",
             f"Targets: offset within {OFFSET_TOL_FRAMES:g} frame on >= {100 * TARGET_SHARE:.0f} % of the captures whose "
             f"motion excites it ({summary['n_excited']} of {summary['n_captures']}: the offset estimator is "
             f"confident); X^IC within {ROT_TOL_DEG:g} deg and {100 * TRANS_TOL_M:g} cm on the components reported "
             f"observable ({summary['n_with_observable']} captures with at least one observable direction, "
             f"{summary['observable_directions_mean']:.1f} of 3 on average; the paper's X^IC scored on the same ones).",
             "", *_headline(summary), ""]
    for m, s in summary["methods"].items():
        lines.append(f"- {m}: offset target {'met' if s['offset_target_met'] else 'NOT met'}, X^IC target "
                     f"{'met' if s['xic_target_met'] else 'NOT met'}; median registration time "
                     f"{_f(s['runtime_s_median'])} s.")
    lines += ["", "Per capture (paper / motion). Noise: camera cm / deg / outliers % / drift factor. "
              "Observable: per hand-eye direction, x observable.", "",
              "| capture | s | true offset (s) | X^IC cm / deg | noise | excited (sigma, frames) | offset err (frames) | "
              "observable | rot err obs (deg) | trans err obs (cm) | rot err (deg) | trans err (cm) |",
              "|---|---:|---:|---:|---:|---|---:|:-:|---:|---:|---:|---:|"]
    lines += [_row_line(r) for r in rows]
    errors = [f"- {r['capture']}: {m}: {r[f'{m}_error']}" for r in rows for m in METHODS if f"{m}_error" in r]
    return lines + ([""] + ["Failures:"] + errors if errors else [])
