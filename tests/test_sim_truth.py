"""The simulator's ground truth: every scenario builds, is deterministic, and keeps its promises.

Checked on the truth itself (forward kinematics of the body, the object poses): the contacting
wrists stay on the object's contact points, hinged and dragged objects obey their constraints and
never move outside contact, the chair turns, the walks have human speeds and head bob, the path
stays in the room and off the furniture, and objects are in view from afar before and after.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from hops_graph.errors import ConfigError
from hops_graph.core.geometry import rotation_angle, transform_points, yaw_of
from hops_graph.core.kinematics import forward_kinematics
from hops_graph.core.arm_ik import arm_chain, correct_arm_ik, two_bone_ik
from hops_graph.sim.clearance import ClearanceMap
from hops_graph.sim.motion import Path2D, ease, posture_shoulders, walk_timing
from hops_graph.sim.scenarios import DEFAULT_SCENARIO, SCENARIOS, ScenarioConfig, build_truth
from hops_graph.sim.scene import default_flat
from hops_graph.sim.truth import contact_errors
from hops_graph.core.skeleton import default_skeleton

CMU = Path(__file__).resolve().parents[1].parent / "shared/data/real/cmu_mocap"
#: long-walk is built shorter in most tests (the default length is checked once).
SHORT = ScenarioConfig(long_walk_duration_s=160.0)
QUICK = ("drag-chair", "push-table", "open-door", "two-objects", "long-walk")


@lru_cache(maxsize=None)
def truth(scenario: str, seed: int = 0, config: ScenarioConfig = SHORT):
    return build_truth(scenario, seed, config)


@lru_cache(maxsize=None)
def fk(scenario: str, seed: int = 0):
    tr = truth(scenario, seed)
    return forward_kinematics(tr.parents, tr.offsets, tr.local_rotvec, tr.root_translation)


def contact_mask(tr, name: str) -> np.ndarray:
    m = np.zeros(tr.n_frames, bool)
    for c in tr.contacts:
        if c.interval.object == name:
            m |= (tr.t >= c.interval.start) & (tr.t <= c.interval.end)
    return m


# ----------------------------------------------------------------------------- API
def test_scenario_names_and_unknown_scenario():
    assert set(QUICK) <= set(SCENARIOS)
    assert DEFAULT_SCENARIO == "drag-chair"
    with pytest.raises(ConfigError, match="known: drag-chair, push-table"):
        build_truth("juggle", 0)


def test_config_ranges_are_checked():
    for bad in ({"walk_speed_mps": 2.0}, {"body_height_m": 1.2}, {"chair_turn_deg": (30.0, 60.0)},
                {"door_open_deg": (50.0, 95.0)}, {"long_walk_duration_s": 5.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            ScenarioConfig(**bad)
    assert ScenarioConfig().long_walk_duration_s >= 600.0


@pytest.mark.parametrize("scenario", QUICK)
def test_every_scenario_builds_a_valid_truth(scenario):
    tr = truth(scenario)
    n, J = tr.n_frames, len(tr.joint_names)
    assert np.allclose(np.diff(tr.t), 1 / 60.0)
    assert tr.local_rotvec.shape == (n, J, 3) and tr.root_translation.shape == (n, 3)
    assert set(tr.roles) == {"root", "head", "left_hand", "right_hand"}
    assert all(tr.roles[r] in tr.joint_names for r in tr.roles)
    assert tr.scene_points.ndim == 2 and tr.scene_points.shape[1] == 3 and len(tr.scene_points) > 10000
    for name, o in tr.objects.items():
        assert o.T_world_object.shape == (n, 4, 4)
        assert o.model.faces is not None and len(o.model.vertices) >= 8
    assert len(tr.contacts) >= 1
    for c in tr.contacts:
        assert 0.0 < c.interval.start < c.interval.end < tr.t[-1]
        assert set(c.p_object_contact) == set(c.interval.hand_roles)
    # intervals of one object do not overlap
    for name in tr.objects:
        iv = sorted((c.interval.start, c.interval.end) for c in tr.contacts if c.interval.object == name)
        assert all(a[1] < b[0] for a, b in zip(iv[:-1], iv[1:]))


def test_scenario_contents():
    assert [c.interval.hands for c in truth("drag-chair").contacts] == ["both"]
    assert [c.interval.hands for c in truth("push-table").contacts] == ["right"]
    assert [c.interval.hands for c in truth("open-door").contacts] == ["right"]
    two = truth("two-objects")
    assert set(two.objects) == {"chair", "door"} and [c.interval.object for c in two.contacts] == ["chair", "door"]
    assert {o.motion for o in truth("drag-chair").objects.values()} == {"drag"}
    assert truth("open-door").objects["door"].motion == "hinge"


def test_same_seed_same_arrays_other_seed_differs():
    a = build_truth("drag-chair", 3)
    b = build_truth("drag-chair", 3)
    c = build_truth("drag-chair", 4)
    for k in ("t", "local_rotvec", "root_translation", "scene_points"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert np.array_equal(a.objects["chair"].T_world_object, b.objects["chair"].T_world_object)
    assert a.contacts[0].interval == b.contacts[0].interval
    assert a.root_translation.shape != c.root_translation.shape or not np.array_equal(a.root_translation,
                                                                                      c.root_translation)


# ----------------------------------------------------------------------------- contacts and objects
@pytest.mark.parametrize("scenario", QUICK)
def test_hands_stay_on_the_contact_points(scenario):
    tr = truth(scenario)
    for c, e in zip(tr.contacts, contact_errors(tr)):
        assert e.shape[1] == len(c.interval.hand_roles)
        assert e.max() < 0.01, (c.interval, e.max())
        assert e.max() < 1e-6  # the IK is exact where the contact is in reach


@pytest.mark.parametrize("scenario", QUICK)
def test_objects_do_not_move_outside_contact(scenario):
    tr = truth(scenario)
    for name, o in tr.objects.items():
        T = o.T_world_object
        inside = contact_mask(tr, name)
        moved = np.concatenate([[False], (T[1:] != T[:-1]).any(axis=(1, 2))])
        assert not (moved & ~inside).any(), f"{name} moves outside its contacts"
        assert moved.any(), f"{name} never moves"


@pytest.mark.parametrize("scenario", ["drag-chair", "push-table", "long-walk"])
def test_dragged_objects_keep_height_roll_and_pitch_exactly(scenario):
    for name, o in truth(scenario).objects.items():
        if o.motion != "drag":
            continue
        T = o.T_world_object
        assert np.array_equal(T[:, 2, 3], np.full(len(T), T[0, 2, 3]))
        assert np.array_equal(T[:, 2, :3], np.broadcast_to([0.0, 0.0, 1.0], (len(T), 3)))
        assert np.array_equal(T[:, :3, 2], np.broadcast_to([0.0, 0.0, 1.0], (len(T), 3)))


@pytest.mark.parametrize("scenario", ["open-door", "two-objects", "long-walk"])
def test_door_is_a_pure_rotation_about_its_fixed_hinge(scenario):
    tr = truth(scenario)
    door = tr.objects["door"]
    T = door.T_world_object
    assert door.hinge is not None and np.array_equal(door.hinge.axis, [0.0, 0.0, 1.0])
    assert door.hinge.point[2] == 0.0
    assert np.array_equal(T[:, :3, 3], np.broadcast_to(door.hinge.point, (len(T), 3)))  # hinge point fixed
    assert np.array_equal(T[:, 2, :3], np.broadcast_to([0.0, 0.0, 1.0], (len(T), 3)))
    # relative to the resting pose: a rotation about +z only
    R_rel = np.einsum("ji,njk->nik", T[0, :3, :3], T[:, :3, :3])
    assert np.abs(R_rel[:, 2, :2]).max() < 1e-12 and np.abs(R_rel[:, :2, 2]).max() < 1e-12
    ang = np.rad2deg(rotation_angle(R_rel))
    for c in tr.contacts:
        if c.interval.object == "door":
            k = (tr.t >= c.interval.start) & (tr.t <= c.interval.end)
            opened = np.ptp(ang[k])
            assert 60.0 <= opened <= 90.0, opened


@pytest.mark.parametrize("seed", [0, 1])
def test_chair_turns_by_45_degrees_or_more(seed):
    tr = truth("drag-chair", seed)
    yaw = np.unwrap(yaw_of(tr.objects["chair"].T_world_object[:, :3, :3]))
    assert abs(np.rad2deg(yaw[-1] - yaw[0])) >= 45.0
    xy = tr.objects["chair"].T_world_object[:, :2, 3]
    assert np.linalg.norm(xy[-1] - xy[0]) > 1.0


def test_table_is_pushed_with_little_yaw():
    T = truth("push-table").objects["table"].T_world_object
    assert np.linalg.norm(T[-1, :2, 3] - T[0, :2, 3]) > 0.8
    assert abs(np.rad2deg(np.unwrap(yaw_of(T[:, :3, :3]))[-1] - yaw_of(T[0, :3, :3]))) < 10.0


# ----------------------------------------------------------------------------- the body
@pytest.mark.parametrize("scenario", QUICK)
def test_walking_speed_head_height_and_bob(scenario):
    tr = truth(scenario)
    x, _ = fk(scenario)
    root = x[:, 0, :2]
    head = x[:, tr.joint_names.index(tr.roles["head"])]
    H = tr.extra["body_height_m"]
    assert (head[:, 2] > 0.7 * H).all() and (head[:, 2] < 0.95 * H).all()
    w = 30  # half a second
    walks = [s for s in tr.extra["segments"] if s["kind"] == "walk" and s["end"] - s["start"] >= 1.0]
    assert walks
    bobs = []
    for s in walks:
        k = np.flatnonzero((tr.t >= s["start"]) & (tr.t <= s["end"]))
        v = np.linalg.norm(root[k[w:]] - root[k[:-w]], axis=1) / (w / 60.0)
        assert 0.78 <= v.min() and v.max() <= 1.52, (s, v.min(), v.max())
        z = head[k, 2]
        bobs.append(np.median([np.ptp(z[i:i + 60]) for i in range(0, len(z) - 60, 30)]))
    assert 0.015 <= np.median(bobs) <= 0.08, bobs


@pytest.mark.parametrize("scenario", QUICK)
def test_path_stays_in_the_room_and_off_the_furniture(scenario):
    tr = truth(scenario)
    x, _ = fk(scenario)
    room = default_flat()
    cm = ClearanceMap(room)
    sx, sy = room.size
    root = x[:, 0, :2]
    assert (root > 0.2).all() and (root[:, 0] < sx - 0.2).all() and (root[:, 1] < sy - 0.2).all()
    assert cm.clearance(root).min() >= 0.18
    # feet on (not through) the floor
    assert x[:, :, 2].min() > -0.03
    # and off the resting objects (the pelvis is never inside an object's footprint)
    for name, o in tr.objects.items():
        loc = transform_points(np.linalg.inv(o.T_world_object), np.column_stack([root, np.zeros(len(root))]))
        lo, hi = o.model.vertices.min(axis=0), o.model.vertices.max(axis=0)
        inside = (loc[:, 0] > lo[0]) & (loc[:, 0] < hi[0]) & (loc[:, 1] > lo[1]) & (loc[:, 1] < hi[1])
        assert not inside.any(), name


@pytest.mark.parametrize("scenario", ["drag-chair", "push-table", "open-door"])
def test_objects_are_seen_from_afar_before_and_after(scenario):
    tr = truth(scenario)
    x, R = fk(scenario)
    j = tr.joint_names.index(tr.roles["head"])
    for c in tr.contacts:
        o = tr.objects[c.interval.object]
        centre = transform_points(o.T_world_object, o.model.vertices.mean(axis=0))
        d = centre - x[:, j]
        dist = np.linalg.norm(d, axis=1)
        ang = np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", R[:, j, :, 0], d) / dist, -1, 1)))
        seen = (dist >= 1.5) & (ang < 25.0)
        assert seen[tr.t < c.interval.start].sum() >= 30, "not in view before"
        assert seen[tr.t > c.interval.end].sum() >= 30, "not in view after"


@pytest.mark.slow
def test_long_walk_default_length_and_several_interactions():
    tr = build_truth("long-walk", 1)  # default config: at least 10 minutes
    assert tr.t[-1] >= 600.0
    assert len(tr.contacts) >= 6
    assert {c.interval.object for c in tr.contacts} == {"chair", "table", "door"}
    assert max(sum(c.interval.object == n for c in tr.contacts) for n in tr.objects) >= 2
    for c, e in zip(tr.contacts, contact_errors(tr)):
        assert e.max() < 0.01


def test_other_body_heights_and_speeds():
    for cfg in (ScenarioConfig(body_height_m=1.55, walk_speed_mps=0.85),
                ScenarioConfig(body_height_m=1.95, walk_speed_mps=1.45)):
        for scenario in ("push-table", "open-door"):
            tr = build_truth(scenario, 2, cfg)
            assert max(e.max() for e in contact_errors(tr)) < 0.01


# ----------------------------------------------------------------------------- building blocks
def test_two_bone_ik_reaches_and_keeps_bone_lengths():
    sk = default_skeleton(1.75)
    chain = arm_chain(sk.parents, sk.offsets, sk.index("left_wrist"))
    rng = np.random.default_rng(0)
    n = 200
    S = rng.normal(size=(n, 3))
    Rp = np.tile(np.eye(3), (n, 1, 1))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    P = S + d * rng.uniform(0.2, 0.95, (n, 1)) * chain.length
    pole = np.tile([-0.4, 0.5, -0.8], (n, 1))
    R_sh, R_el, reach = two_bone_ik(S, Rp, P, pole, chain)
    E = S + np.einsum("nij,j->ni", R_sh, chain.L1 * chain.b1)
    W = E + np.einsum("nij,njk,k->ni", R_sh, R_el, chain.L2 * chain.b2)
    assert np.abs(W - P).max() < 1e-9
    assert np.all(reach < 1.0)
    # the elbow bends on the pole's side of the shoulder-wrist line
    t = (P - S) / np.linalg.norm(P - S, axis=1, keepdims=True)
    off = (E - S) - np.einsum("ni,ni->n", E - S, t)[:, None] * t
    assert (np.einsum("ni,ni->n", off, pole - np.einsum("ni,ni->n", pole, t)[:, None] * t) > 0).all()


def test_correct_arm_ik_is_identity_at_the_original_wrist():
    sk = default_skeleton(1.75)
    chain = arm_chain(sk.parents, sk.offsets, sk.index("right_wrist"))
    rng = np.random.default_rng(1)
    n = 50
    from hops_graph.core.geometry import rotvec_to_matrix

    R_sh = rotvec_to_matrix(rng.normal(scale=0.6, size=(n, 3)))
    R_el = rotvec_to_matrix(np.column_stack([np.zeros(n), np.zeros(n), rng.uniform(0.3, 1.5, n)]))
    S, Rp = np.zeros((n, 3)), np.tile(np.eye(3), (n, 1, 1))
    E = np.einsum("nij,j->ni", R_sh, chain.L1 * chain.b1)
    W = E + np.einsum("nij,njk,k->ni", R_sh, R_el, chain.L2 * chain.b2)
    pole = np.tile([0.0, 0.0, -1.0], (n, 1))
    a, b, _ = correct_arm_ik(S, Rp, R_sh, R_el, E, W, chain, pole)
    assert np.abs(a - R_sh).max() < 1e-9 and np.abs(b - R_el).max() < 1e-9
    a, b, _ = correct_arm_ik(S, Rp, R_sh, R_el, E, W + 0.05, chain, pole)
    W2 = np.einsum("nij,j->ni", a, chain.L1 * chain.b1) + np.einsum("nij,njk,k->ni", a, b, chain.L2 * chain.b2)
    assert np.abs(W2 - (W + 0.05)).max() < 1e-9


def test_walk_timing_speeds_and_ease():
    path = Path2D(np.array([[0.0, 0.0], [4.0, 0.0], [6.0, 2.0], [6.0, 5.0]]))
    tm = walk_timing(path, 1.2, 60.0)
    v = np.gradient(tm.s) * 60.0
    assert abs(tm.s[0]) < 1e-12 and abs(tm.s[-1] - path.length) < 0.01
    assert v.max() <= 1.21 and np.all(np.diff(tm.s) >= 0)
    assert np.abs(v[tm.label == 1] - 1.2).max() <= 0.04  # "walk" frames are at the cruise speed
    u = np.linspace(0, 1, 101)
    s = ease(u, 0.3)
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) >= 0)


def test_posture_leans_forward_and_crouches_down():
    sk = default_skeleton(1.75)
    up, lean, low = posture_shoulders(sk, 0.0, 0.0), posture_shoulders(sk, 0.6, 0.0), posture_shoulders(sk, 0.0, 0.1)
    assert np.allclose(up[:, 2], up[0, 2]) and up[0, 1] > 0 > up[1, 1]
    assert (lean[:, 0] > up[:, 0] + 0.1).all()
    assert np.allclose(low[:, 2], up[:, 2] - 0.1)


# ----------------------------------------------------------------------------- BVH-driven truth
def _clip(name: str) -> Path:
    p = CMU / name
    if not p.is_file():
        pytest.skip(f"real CMU clip {p} is not available (shared data not mounted)")
    return p


@pytest.mark.parametrize("clip", ["81_07.bvh", "35_01.bvh"])
def test_bvh_driven_truth_holds_the_crate(clip):
    path = _clip(clip)
    tr = build_truth("drag-chair", 0, ScenarioConfig(rate_hz=60.0), motion_bvh=path)
    assert "Hips" in tr.joint_names and len(tr.joint_names) == 31  # the clip's own skeleton
    assert np.allclose(np.diff(tr.t), 1 / 60.0)
    assert tr.t[-1] > 2.5
    (c,) = tr.contacts
    assert c.interval.hands == "both" and c.interval.end - c.interval.start >= 1.5
    e = contact_errors(tr)[0]
    assert e.max() < 0.01
    T = tr.objects["crate"].T_world_object
    inside = contact_mask(tr, "crate")
    moved = np.concatenate([[False], (T[1:] != T[:-1]).any(axis=(1, 2))])
    assert moved.any() and not (moved & ~inside).any()
    assert np.array_equal(T[:, 2, 3], np.zeros(len(T))) and np.array_equal(T[:, 2, :3], np.tile([0.0, 0.0, 1.0], (len(T), 1)))
    # the placed clip stays inside the room
    x, _ = forward_kinematics(tr.parents, tr.offsets, tr.local_rotvec, tr.root_translation)
    assert ClearanceMap(default_flat()).clearance(x[:, 0, :2]).min() > 0.2
    # same seed, same truth
    tr2 = build_truth("drag-chair", 0, ScenarioConfig(rate_hz=60.0), motion_bvh=path)
    assert np.array_equal(tr.local_rotvec, tr2.local_rotvec) and np.array_equal(T, tr2.objects["crate"].T_world_object)


def test_bvh_pull_clip_contact_is_where_the_hands_pull():
    tr = build_truth("drag-chair", 0, motion_bvh=_clip("81_07.bvh"))
    assert tr.extra["object_follows"] == "hands"
    T = tr.objects["crate"].T_world_object
    assert np.linalg.norm(T[-1, :2, 3] - T[0, :2, 3]) > 1.0  # pulled over a metre or more


@pytest.mark.parametrize("clip", ["81_07.bvh", "35_01.bvh"])
def test_bvh_capture_sees_the_crate_before_and_after_the_contact(clip):
    from hops_graph.sim.sensors import simulate_sensors

    tr = build_truth("drag-chair", 0, motion_bvh=_clip(clip))
    (c,) = tr.contacts
    seg = {s["kind"]: s for s in tr.extra["segments"]}
    # the contact lies inside the clip part, with a walk-in before and a walk-out after it
    assert seg["walk-in"]["end"] <= c.interval.start and c.interval.end <= seg["walk-out"]["start"]
    assert seg["walk-in"]["end"] >= 2.0 and seg["walk-out"]["end"] - seg["walk-out"]["start"] >= 2.0
    # the pose is continuous across the joins (no jumps in any joint's position), the head smooth throughout
    x, _ = forward_kinematics(tr.parents, tr.offsets, tr.local_rotvec, tr.root_translation)
    step = np.linalg.norm(np.diff(x, axis=0), axis=2)
    for k in (int(round(seg["walk-in"]["end"] * 60)), int(round(seg["walk-out"]["start"] * 60))):
        assert step[k - 5:k + 5].max() < 0.02
    assert step[:, tr.joint_names.index(tr.roles["head"])].max() < 0.05
    cap, _ = simulate_sensors(tr, 0)
    off = cap.gt.calib.camera_time_offset
    loc = cap.objects["crate"].localizations
    t_loc = loc.t[loc.valid] + off
    assert (t_loc < c.interval.start).sum() >= 10 and (t_loc > c.interval.end).sum() >= 10
    assert (cap.camera.confidence >= 0.5).sum() >= 30
