"""The object measures of :func:`~hops_graph.evaluation.metrics.evaluate`: per object E_obj (against
the true model or the ``gt/points`` clouds), the contact summaries of its intervals and the
violation of its motion constraint; then their overall values (definitions in
:mod:`hops_graph.evaluation.metrics`)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from ..core.capture import Capture
from ..core.geometry import invert_pose, transform_points
from .contacts import _contact_frames, _interactions, _orphan_interactions, _put_contact_summary
from .context import _NO_GT, _Context, _mean
from .measures import drag_violation, hinge_violation, object_chamfer, static_violation


def _cloud_frames(points_dir: Path | None) -> np.ndarray:
    """Body-frame indices of the ``gt/points/frame_<index>.npy`` files, sorted."""
    if points_dir is None or not Path(points_dir).is_dir():
        return np.zeros(0, np.int64)
    idx = []
    for f in Path(points_dir).glob("frame_*.npy"):
        try:
            idx.append(int(f.stem[len("frame_"):]))
        except ValueError:
            continue
    return np.array(sorted(idx), np.int64)


def _cloud_chamfer(capture: Capture, frames: np.ndarray, p_object: np.ndarray, T_est: np.ndarray,
                   T_gt: np.ndarray, tree_object: cKDTree, radius: float) -> np.ndarray:
    """E_obj per frame (F,) m against the gt cloud points within ``radius`` of the true object
    (found with the model's KD-tree in the object frame); NaN where the cloud holds none."""
    out = np.full(len(frames), np.nan)
    for k, i in enumerate(frames):
        cloud = capture.gt.frame_points(int(i))
        T_object_world = invert_pose(T_gt[i])
        local = transform_points(T_object_world, cloud[np.isfinite(cloud).all(axis=1)])
        near, _ = tree_object.query(local, distance_upper_bound=radius)
        mine = local[np.isfinite(near)]
        if len(mine):
            q = transform_points(T_object_world @ T_est[i], p_object)
            out[k] = cKDTree(mine).query(q, workers=-1)[0].mean()
    return out


def _e_obj(c: _Context, name: str, T_est: np.ndarray, T_gt: np.ndarray, contact_idx: np.ndarray,
           cloud_frames: np.ndarray, o: dict, oi: dict) -> None:
    """e_obj_cm over the strided frames and e_obj_contact_cm over the contact frames, in one pass."""
    obj, cfg, path = c.capture.objects[name], c.cfg, f"objects.{name}"
    p_obj = obj.model.sample_points(cfg.n_model_points, seed=cfg.seed)
    tree = cKDTree(np.vstack([p_obj, obj.model.sample_points(cfg.n_reference_points, seed=cfg.seed + 1)]))
    if len(cloud_frames):
        oi["e_obj_reference"] = "gt_points"
        sets = {"e_obj_cm": c.strided(cloud_frames),
                "e_obj_contact_cm": c.strided(np.intersect1d(cloud_frames, contact_idx))}
        both = np.union1d(*sets.values())
        d = _cloud_chamfer(c.capture, both, p_obj, T_est, T_gt, tree, cfg.gt_points_radius_m)
    else:
        oi["e_obj_reference"] = "gt_model"
        sets = {"e_obj_cm": c.frames, "e_obj_contact_cm": c.strided(contact_idx)}
        both = np.union1d(*sets.values())
        d = object_chamfer(p_obj, T_est[both], T_gt[both], tree)
    for key, idx in sets.items():
        di = d[np.searchsorted(both, idx)]
        ok = np.isfinite(di)
        oi[key.replace("_cm", "_frames")] = int(ok.sum())
        if len(idx) == 0:  # only the contact set can be empty
            why = (f"object '{name}' has no contact frames" if len(contact_idx) == 0 else
                   f"no gt point cloud falls in the contact frames of '{name}'")
        else:  # only clouds can miss the object
            why = (f"none of the {len(idx)} gt point clouds holds points within "
                   f"{cfg.gt_points_radius_m} m of the true '{name}'")
        c.rep.put(o, key, 100.0 * di[ok].mean() if ok.any() else None, f"{path}.{key}", why)


def _constraint(c: _Context, name: str, T_est: np.ndarray, o: dict, oi: dict) -> None:
    """constraint_violation_{mm,deg} (mean) and _max_ of the object's motion class."""
    obj, path = c.capture.objects[name], f"objects.{name}"
    if obj.motion == "hinge" and obj.hinge is not None:
        kind, (lin, ang) = "hinge: hinge point off its axis, axis tilt", hinge_violation(T_est, obj.hinge)
    elif obj.motion == "drag":
        kind, (lin, ang) = "drag: height change, roll/pitch change", drag_violation(T_est)
    elif obj.motion == "static":
        kind, (lin, ang) = "static: translation and rotation change", static_violation(T_est)
    else:
        kind = lin = ang = None
    oi["constraint"] = kind or f"{obj.motion}: none"
    why = f"a '{obj.motion}' object has no motion constraint"
    lin_mm = 1000.0 * np.abs(lin) if kind else None
    ang_deg = np.rad2deg(ang) if kind else None
    for key, v in (("constraint_violation_mm", lin_mm), ("constraint_violation_deg", ang_deg)):
        c.rep.put(o, key, v.mean() if kind else None, f"{path}.{key}", why)
        mkey = key.replace("violation_", "violation_max_")
        c.rep.put(o, mkey, v.max() if kind else None, f"{path}.{mkey}", why)


def _object_measures(c: _Context, overall: dict) -> tuple[dict, list]:
    """Per object: E_obj, end pose errors, contact gaps, constraints; then their overall values."""
    gt, N = c.gt, len(c.t)
    objects, interactions = {}, [None] * len(c.capture.contacts)  # in the order of contacts.json
    use_clouds = gt is not None and c.cfg.use_gt_points
    cloud_frames = _cloud_frames(gt.points_dir) if use_clouds else np.zeros(0, np.int64)
    cloud_frames = cloud_frames[cloud_frames < N]
    end_pos_all, end_rot_all, gaps_all = [], [], []
    for name in c.capture.objects:
        objects[name], end_pos, end_rot, gaps = _one_object(c, name, cloud_frames, interactions)
        end_pos_all += end_pos
        end_rot_all += end_rot
        gaps_all += gaps
    _orphan_interactions(c, interactions)
    _objects_overall(c, overall, objects, end_pos_all, end_rot_all, gaps_all)
    return objects, interactions


def _one_object(c: _Context, name: str, cloud_frames: np.ndarray,
                interactions: list) -> tuple[dict, list, list, list]:
    """The entry of object ``name`` in ``objects`` (its interactions go into ``interactions``),
    with its end position errors (cm), end rotation errors (deg) and gap samples (m)."""
    gt, rep, obj = c.gt, c.rep, c.capture.objects[name]
    o, path = {}, f"objects.{name}"
    T_est = np.asarray(c.result.objects[name], np.float64)
    T_gt = gt.objects[name][1] if (gt is not None and name in gt.objects) else None
    why_gt = _NO_GT if gt is None else f"gt/ has no poses of object '{name}'"
    mine = [iv for iv in c.capture.contacts if iv.object == name]
    contact_idx = _contact_frames(c.t, mine)
    oi = c.info["objects"][name] = {"motion": obj.motion, "n_interactions": len(mine)}

    if T_gt is None:
        rep.put(o, "e_obj_cm", None, f"{path}.e_obj_cm", why_gt)
        rep.put(o, "e_obj_contact_cm", None, f"{path}.e_obj_contact_cm", why_gt)
    else:
        _e_obj(c, name, T_est, T_gt, contact_idx, cloud_frames, o, oi)

    end_pos, end_rot, gaps = _interactions(c, name, T_est, T_gt, why_gt, interactions)
    none_why = f"object '{name}' has no contact intervals"
    why_end = (why_gt if T_gt is None else "no interval holds a body frame") if mine else none_why
    _put_contact_summary(rep, o, path, end_pos, end_rot, gaps, why_end, none_why)
    oi["contact_reference"] = "gt" if T_gt is not None else "estimate"
    _constraint(c, name, T_est, o, oi)
    return o, end_pos, end_rot, gaps


def _objects_overall(c: _Context, overall: dict, objects: dict, end_pos: list, end_rot: list,
                     gaps: list) -> None:
    """The overall E_obj, contact summaries and constraint violations over all objects."""
    gt, rep = c.gt, c.rep
    vals = [o["e_obj_cm"] for o in objects.values()]
    no_obj = "the capture has no objects"
    rep.put(overall, "e_obj_cm", _mean(vals), "overall.e_obj_cm",
            no_obj if not objects else _NO_GT if gt is None else "no object has an E_obj value")
    rep.put(overall, "e_obj_contact_cm", _mean([o["e_obj_contact_cm"] for o in objects.values()]),
            "overall.e_obj_contact_cm",
            no_obj if not objects else _NO_GT if gt is None else "no object has an E_obj value in contact frames")
    if any(v is None for v in vals) and any(v is not None for v in vals):
        c.info["e_obj_cm_objects"] = [n for n, o in objects.items() if o["e_obj_cm"] is not None]
    why_end = ("the capture has no contact intervals" if not c.capture.contacts else
               _NO_GT if gt is None else "no contact interval has ground truth of its object")
    _put_contact_summary(rep, overall, "overall", end_pos, end_rot, gaps, why_end,
                         "the capture has no contact intervals")
    c.info["contact_reference"] = "gt" if gt is not None else "estimate (no gt/: measures sliding only)"
    why_c = "no object has a motion constraint (drag, hinge or static)"
    for key in ("constraint_violation_mm", "constraint_violation_deg"):
        rep.put(overall, key, _mean([o[key] for o in objects.values()]), f"overall.{key}", why_c)
        mkey = key.replace("violation_", "violation_max_")
        maxima = [o[mkey] for o in objects.values() if o[mkey] is not None]
        rep.put(overall, mkey, max(maxima) if maxima else None, f"overall.{mkey}", why_c)
