"""What ``hops-graph tune`` minimizes (issue 13): an expression over a solve's measures.

``--objective`` is an arithmetic expression (numbers, ``+ - * /``, parentheses) over measure
names: the evaluator's overall measures where the captures have ``gt/`` (``head_ate_m``,
``e_obj_cm``, ``contact_gap_cm``, ``mpjpe_cm``, ...) and the truth-free
``holdout_camera_m``, for real recordings (:func:`holdout_camera_error`). The objective of a trial
is the mean over the captures of the expression; lower is better. A measure that a capture does
not have (no ``gt/``, no object) makes the trial fail with the reason, it is never read as 0.

Truth-free: ``holdout_camera_m`` hides every ``holdout_every``-th gated camera localization
(a tenth by default, seeded offset) before the solve, then predicts the camera at those frames
from the solution (the head at ``t_camera + offset``, composed with the solver's X^IC) and
scores the prediction against the hidden localizations: the median position error (m), robust
to the localizations' outliers as the solvers are. A noise model that lets the solution follow
the localizations too closely (or too loosely) predicts the hidden ones worse.
"""
from __future__ import annotations

import ast
import operator
from dataclasses import dataclass, replace

import numpy as np

from ..errors import ConfigError

HOLDOUT = "holdout_camera_m"
_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv}


@dataclass(frozen=True)
class Objective:
    """A parsed ``--objective``: the ``text``, the measure ``names`` it reads and the syntax
    tree it evaluates."""

    text: str
    names: tuple[str, ...]
    tree: ast.AST

    @property
    def needs_holdout(self) -> bool:
        return HOLDOUT in self.names

    def value(self, measures: dict[str, float]) -> float:
        """The expression on ``measures`` (a measure missing or not finite raises ConfigError)."""
        return float(_eval(self.tree, measures, self.text))


def _check(node: ast.AST, text: str, names: list[str]) -> None:
    if isinstance(node, ast.Expression):
        _check(node.body, text, names)
    elif isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        _check(node.left, text, names)
        _check(node.right, text, names)
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        _check(node.operand, text, names)
    elif isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        pass
    elif isinstance(node, ast.Name):
        names.append(node.id)
    else:
        raise ConfigError(f"--objective {text!r}: only numbers, measure names, + - * / and parentheses "
                          f"are allowed (found {type(node).__name__})")


def parse_objective(text: str) -> Objective:
    """Parse ``--objective``; one :class:`ConfigError` for a malformed expression."""
    if not isinstance(text, str) or not text.strip() or len(text) > 500:
        raise ConfigError("--objective must be a non-empty expression of at most 500 characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise ConfigError(f"--objective {text!r} is not an arithmetic expression") from None
    names: list[str] = []
    _check(tree, text, names)
    if not names:
        raise ConfigError(f"--objective {text!r} names no measure (e.g. head_ate_m, e_obj_cm, {HOLDOUT})")
    return Objective(text.strip(), tuple(dict.fromkeys(names)), tree)


def _eval(node: ast.AST, m: dict[str, float], text: str) -> float:
    if isinstance(node, ast.Expression):
        return _eval(node.body, m, text)
    if isinstance(node, ast.BinOp):
        return _OPS[type(node.op)](_eval(node.left, m, text), _eval(node.right, m, text))
    if isinstance(node, ast.UnaryOp):
        v = _eval(node.operand, m, text)
        return -v if isinstance(node.op, ast.USub) else v
    if isinstance(node, ast.Constant):
        return float(node.value)
    v = m.get(node.id)
    if v is None or not np.isfinite(v):
        raise ConfigError(f"--objective {text!r}: measure '{node.id}' is not available for this capture"
                          + (" (no gt/?)" if node.id != HOLDOUT else ""))
    return float(v)


def hide_localizations(capture, every: int, seed: int):
    """``capture`` with every ``every``-th gated camera localization (from a seeded start) given
    confidence 0, so that no solver uses it, and the indices (K,) of those frames."""
    cam = capture.camera
    gated = np.flatnonzero(cam.gated())
    start = int(np.random.default_rng(seed).integers(every)) if every > 1 else 0
    hidden = gated[start::every]
    conf = cam.confidence.copy()
    conf[hidden] = 0.0
    return replace(capture, camera=replace(cam, confidence=conf)), hidden


def _time_offset(result) -> float:
    st = result.stats.to_dict()
    cal = st.get("calibration") or {}
    if cal.get("camera_time_offset_s") is not None:
        return float(cal["camera_time_offset_s"])
    reg = st.get("registration") or {}
    if reg.get("camera_time_offset_s") is not None:
        return float(reg["camera_time_offset_s"])
    raise ConfigError(f"solver {result.solver} reports no camera time offset in its stats; "
                      f"{HOLDOUT} needs one")


def holdout_camera_error(result, capture, hidden: np.ndarray) -> float:
    """The median distance (m) between the hidden localizations of ``capture`` (indices
    ``hidden``) and the camera the solution ``result`` predicts at their times."""
    from ..core.geometry import interpolate_poses, make_pose
    from ..core.kinematics import body_fk

    if result.T_head_camera is None:
        raise ConfigError(f"solver {result.solver} reports no X^IC; {HOLDOUT} needs one")
    x, R = body_fk(result.body)
    h = result.body.joint_index(result.roles["head"])
    T_head = make_pose(R[:, h], x[:, h])
    tb = capture.camera.t[hidden] + _time_offset(result)
    pred = interpolate_poses(result.body.t, T_head, tb) @ result.T_head_camera
    err = np.linalg.norm(pred[:, :3, 3] - capture.camera.T_world_camera[hidden, :3, 3], axis=1)
    err = err[np.isfinite(err)]
    if len(err) == 0:
        raise ConfigError(f"{HOLDOUT}: none of the {len(hidden)} hidden localizations lies inside the solution")
    return float(np.median(err))
