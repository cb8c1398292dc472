"""The one result object that every solver returns and everything else reads.

:class:`SolveResult` holds the refined body (as a :class:`~hops_graph.core.capture.BodyStream` in the
scene frame W), every object's pose at every body frame, the resolved configuration, the run
time of each stage, the solver's statistics (:class:`~hops_graph.stats.SolveStats`), the
measures against the ground truth (:class:`~hops_graph.evaluation.types.Metrics`) and the path of
the capture it was solved from. :func:`write_result` writes the result folder of
``docs/format.md`` (atomically); :func:`read_result` reads it back, folders written before the
typed statistics too.

``stats.json`` keeps the capture's path where it always was, as ``stats.capture_path`` (written
when :attr:`SolveResult.capture_path` is set); reading a folder moves it back to the field.
"""
from __future__ import annotations

import json
import logging
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from . import RESULT_FORMAT, RESULT_VERSION  # defined at the package's top: outputs reads it too
from .core.capture import BodyStream
from .core.geometry import make_pose, pose_to_tum
from .core.kinematics import forward_kinematics
from .errors import CaptureError
from .evaluation.types import Metrics, as_metrics, metrics_dict
from .stats import SolveStats

log = logging.getLogger(__name__)

#: The key of ``stats.json``'s ``stats`` object that holds :attr:`SolveResult.capture_path`.
CAPTURE_PATH_KEY = "capture_path"


@dataclass
class SolveResult:
    """What a solver estimated for one capture.

    ``body`` is the refined motion in W on the body clock (root rotation relative to W);
    ``roles`` maps ``root``/``head``/``left_hand``/``right_hand`` to joint names;
    ``objects`` maps an object name to ``T_world_object`` (N,4,4) at every body frame;
    ``object_covariance`` optionally maps a name to (N,6,6) marginal covariances (tangent space,
    rotation first, rad^2 and m^2); ``T_head_camera`` the camera-to-head calibration the solver
    used (4,4) or None; ``stage_times`` seconds per stage; ``stats`` the solver's statistics
    (:class:`~hops_graph.stats.SolveStats`: iterations, error per factor family before/after,
    calibration, the solver's own figures); ``metrics`` the measures
    (:class:`~hops_graph.evaluation.types.Metrics`), set by :func:`hops_graph.pipeline.solve` when
    the capture has ``gt/``; ``capture_path`` the capture folder the result was solved from, when
    it was read from one (``hops-graph run``; the exporters find the object models there).
    A plain dict given for ``stats`` or ``metrics`` is wrapped in its type.
    """

    solver: str
    capture_name: str
    body: BodyStream
    roles: dict[str, str]
    objects: dict[str, np.ndarray]
    config: Any = None
    stage_times: dict[str, float] = field(default_factory=dict)
    stats: SolveStats = field(default_factory=SolveStats)
    metrics: Metrics | None = None
    object_covariance: dict[str, np.ndarray] | None = None
    T_head_camera: np.ndarray | None = None
    capture_path: Path | None = None

    def __post_init__(self):
        if not isinstance(self.stats, SolveStats):
            self.stats = SolveStats.from_dict(self.stats)
        self.metrics = as_metrics(self.metrics)
        if self.capture_path is not None:
            self.capture_path = Path(self.capture_path)

    @property
    def t(self) -> np.ndarray:
        return self.body.t

    @cached_property
    def _fk(self) -> tuple[np.ndarray, np.ndarray]:
        b = self.body
        return forward_kinematics(b.parents, b.offsets, b.local_rotvec, b.root_translation)

    @property
    def joint_positions(self) -> np.ndarray:
        """World joint positions (N,J,3) m."""
        return self._fk[0]

    def T_world_joint(self, name: str) -> np.ndarray:
        """World poses (N,4,4) of joint ``name``."""
        j = self.body.joint_index(name)
        x, R = self._fk
        return make_pose(R[:, j], x[:, j])

    def role_positions(self, role: str) -> np.ndarray:
        return self.joint_positions[:, self.body.joint_index(self.roles[role])]

    @property
    def T_world_root(self) -> np.ndarray:
        return self.T_world_joint(self.roles["root"])

    @property
    def T_world_head(self) -> np.ndarray:
        return self.T_world_joint(self.roles["head"])

    @property
    def runtime_s(self) -> float:
        return float(sum(self.stage_times.values()))

    def evolve(self, **changes) -> SolveResult:
        """A new result with ``changes`` (:func:`dataclasses.replace`); the forward kinematics
        already computed are kept when the body is not among them."""
        new = replace(self, **changes)
        if "body" not in changes and "_fk" in self.__dict__:
            new.__dict__["_fk"] = self.__dict__["_fk"]
        return new

    def format_stages(self) -> str:
        """``registration 0.80 s, build 0.97 s, ...``: the time of each stage."""
        return ", ".join(f"{k} {v:.2f} s" for k, v in self.stage_times.items())

    def stats_dict(self) -> dict:
        """The ``stats`` object of ``stats.json``: the solver's statistics, then the capture's path."""
        d = self.stats.to_dict()
        if self.capture_path is not None:
            d[CAPTURE_PATH_KEY] = str(self.capture_path)
        return d


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if np.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    return x


def write_json(path: str | Path, data: dict) -> None:
    """JSON with numpy values converted and non-finite numbers written as null."""
    Path(path).write_text(json.dumps(_jsonable(data), indent=2, sort_keys=False))


def write_tum(path: str | Path, t: np.ndarray, T: np.ndarray) -> None:
    """A TUM trajectory file ``timestamp tx ty tz qx qy qz qw`` (evo reads it)."""
    rows = pose_to_tum(t, T)
    np.savetxt(path, rows, fmt="%.17g", header="timestamp tx ty tz qx qy qz qw")  # exact round trips


def write_result(res: SolveResult, out: str | Path, overwrite: bool = False,
                 inputs: Iterable[str | Path] = ()) -> Path:
    """Write the result folder: trajectory.npz, TUM files, config.toml, stats.json, metrics.json.

    The folder is written beside ``out`` and swapped in complete (:mod:`hops_graph.outputs`). An
    existing non-empty ``out`` is replaced only with ``overwrite`` and only when it is a result
    folder of ours; ``out`` may never be nor contain the capture (``res.capture_path``)
    or one of ``inputs``. Raises :class:`~hops_graph.outputs.OutputError` otherwise.
    """
    from .outputs import claim_output, staged_dir

    ins = [*inputs, *([res.capture_path] if res.capture_path is not None else [])]
    dest = claim_output(out, "result", force=overwrite, inputs=ins)
    with staged_dir(dest) as tmp:
        b = res.body
        arrays = {
            "t": b.t, "T_world_root": res.T_world_root, "T_world_head": res.T_world_head,
            "joint_names": np.array(b.joint_names, dtype=str), "parents": b.parents,
            "offsets": b.offsets, "joint_positions": res.joint_positions,
            "local_rotvec": b.local_rotvec, "root_translation": b.root_translation,
            "role_names": np.array(list(res.roles.keys()), dtype=str),
            "role_joints": np.array(list(res.roles.values()), dtype=str),
        }
        for name, T in res.objects.items():
            arrays[f"object.{name}.T_world_object"] = np.asarray(T, np.float64)
            if res.object_covariance and name in res.object_covariance:
                arrays[f"object.{name}.covariance"] = np.asarray(res.object_covariance[name])
        if res.T_head_camera is not None:
            arrays["T_head_camera"] = np.asarray(res.T_head_camera)
        np.savez(tmp / "trajectory.npz", **arrays)
        write_tum(tmp / "head.tum", b.t, res.T_world_head)
        write_tum(tmp / "root.tum", b.t, res.T_world_root)
        for name, T in res.objects.items():
            write_tum(tmp / f"object_{name}.tum", b.t, T)
        if isinstance(res.config, dict):  # a result read back keeps its config as a plain dict
            import tomli_w

            (tmp / "config.toml").write_text(tomli_w.dumps(res.config), encoding="utf-8")
        elif res.config is not None:
            from .config import dump_toml

            dump_toml(res.config, tmp / "config.toml")
        write_json(tmp / "stats.json", {"format": RESULT_FORMAT, "version": RESULT_VERSION,
                                        "solver": res.solver, "capture": res.capture_name,
                                        "stage_times_s": res.stage_times, "runtime_s": res.runtime_s,
                                        "stats": res.stats_dict()})
        if res.metrics is not None:
            write_json(tmp / "metrics.json", metrics_dict(res.metrics))
    return dest


def read_result(path: str | Path) -> SolveResult:
    """Read a result folder written by :func:`write_result` (the config stays a plain dict).

    Any fault (missing or malformed file, a member of the wrong kind) is one
    :class:`~hops_graph.errors.CaptureError` naming the file.
    """
    root = Path(path)
    if not root.is_dir():
        raise CaptureError(root, "no such result folder" if not root.exists() else "is not a folder")
    try:
        return _read_result(root)
    except CaptureError:
        raise
    except (OSError, ValueError, TypeError, KeyError, IndexError, AttributeError, EOFError,
            RecursionError, UnicodeDecodeError) as e:
        raise CaptureError(root, f"is not a readable hops-graph result folder ({type(e).__name__}: "
                                 f"{str(e)[:200]})") from None


def _read_result(root: Path) -> SolveResult:
    import tomllib

    f = root / "trajectory.npz"
    if not f.exists():
        raise CaptureError(f, "result file is missing (is this a result folder?)")
    try:
        with np.load(f, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except Exception as e:  # zipfile.BadZipFile, a raw member, a pickled object array
        raise CaptureError(f, f"is not a readable npz file ({type(e).__name__})") from None
    for k in ("t", "joint_names", "parents", "offsets", "local_rotvec", "root_translation"):
        if k not in d:
            raise CaptureError(f, "required key is missing", key=k)
    body = BodyStream(d["t"], tuple(str(s) for s in d["joint_names"]), d["parents"].astype(np.int64),
                      d["offsets"], d["local_rotvec"], d["root_translation"])
    roles = dict(zip((str(s) for s in d.get("role_names", [])), (str(s) for s in d.get("role_joints", []))))
    objects, cov = {}, {}
    for k, v in d.items():
        if k.startswith("object.") and k.endswith(".T_world_object"):
            objects[k[len("object."):-len(".T_world_object")]] = v
        if k.startswith("object.") and k.endswith(".covariance"):
            cov[k[len("object."):-len(".covariance")]] = v

    def _json(name: str):
        p = root / name
        if not p.exists():
            return None
        try:
            v = json.loads(p.read_text(encoding="utf-8"))
        except (ValueError, RecursionError, UnicodeDecodeError):
            raise CaptureError(p, "is not valid JSON") from None
        if not isinstance(v, dict):
            raise CaptureError(p, "must hold a JSON object")
        return v

    stats = _json("stats.json") or {}
    config = None
    if (root / "config.toml").exists():
        try:
            config = tomllib.loads((root / "config.toml").read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise CaptureError(root / "config.toml", f"is not valid TOML ({e})") from None
    metrics = _json("metrics.json")
    solver_stats = stats.get("stats") or {}
    if not isinstance(solver_stats, dict):
        log.warning("%s: 'stats' is not a JSON object; the solver statistics are left out", root / "stats.json")
        solver_stats = {}
    solver_stats = dict(solver_stats)
    cap_path = solver_stats.pop(CAPTURE_PATH_KEY, None)
    return SolveResult(solver=str(stats.get("solver", "unknown")), capture_name=str(stats.get("capture", root.name)),
                       body=body, roles=roles, objects=objects, config=config,
                       stage_times=stats.get("stage_times_s", {}), stats=SolveStats.from_dict(solver_stats),
                       metrics=metrics, object_covariance=cov or None,
                       T_head_camera=d.get("T_head_camera"),
                       capture_path=Path(cap_path) if isinstance(cap_path, str) and cap_path else None)
