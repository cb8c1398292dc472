"""The BVH reader: real CMU clips, hand-checked synthetic files, line endings, malformed files."""
from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np
import pytest

import builders as B
from hops_graph.io.bvh import BvhMotion, choose_scale, find_roles, read_bvh
from hops_graph.errors import CaptureError, ConfigError
from hops_graph.core.geometry import rotvec_to_matrix
from hops_graph.core.kinematics import body_fk

CMU = Path(__file__).resolve().parents[1].parent / "shared/data/real/cmu_mocap"

# ----------------------------------------------------------------------------- real clips
# (file, joints, frames, roles) per cmu_mocap/README.md
CLIPS = {
    "35_01.bvh": (31, 359, {"root": "Hips", "head": "Head", "left_hand": "LeftHand",
                            "right_hand": "RightHand"}),
    "131_01.bvh": (31, 994, {"root": "Hips", "head": "Head", "left_hand": "LeftWrist",
                             "right_hand": "RightWrist"}),
}
_cache: dict[str, BvhMotion] = {}


def _clip(name: str) -> BvhMotion:
    path = CMU / name
    if not path.is_file():
        pytest.skip(f"real CMU clip {path} is not available (shared data not mounted)")
    if name not in _cache:
        _cache[name] = read_bvh(path)
    return _cache[name]


def _role_heights(m: BvhMotion) -> dict[str, np.ndarray]:
    """Per-frame height (m) of each role joint above the lowest joint of that frame."""
    x, _ = body_fk(m.body)
    low = x[:, :, 2].min(axis=1)
    return {role: x[:, m.body.joint_index(j), 2] - low for role, j in m.roles.items()}


@pytest.mark.parametrize("name", list(CLIPS))
def test_real_clip_counts_time_and_scale(name):
    m = _clip(name)
    joints, frames, _ = CLIPS[name]
    b = m.body
    assert b.n_joints == joints
    assert b.n_frames == frames
    assert b.local_rotvec.shape == (frames, joints, 3)
    assert b.root_translation.shape == (frames, 3)
    assert b.offsets.shape == (joints, 3)
    assert m.frame_time == pytest.approx(1 / 120, abs=1e-6)
    np.testing.assert_allclose(np.diff(b.t), m.frame_time, rtol=1e-9)
    assert b.t[0] == 0.0
    assert m.scale == 0.0564
    assert m.source == CMU / name
    # the format's contract
    assert b.parents[0] == -1 and all(0 <= b.parents[j] < j for j in range(1, joints))
    assert len(set(b.joint_names)) == joints
    np.testing.assert_array_equal(b.offsets[0], 0.0)
    assert np.isfinite(b.local_rotvec).all() and np.isfinite(b.root_translation).all()
    assert (np.linalg.norm(b.local_rotvec, axis=-1) <= np.pi + 1e-9).all()


@pytest.mark.parametrize("name", list(CLIPS))
def test_real_clip_roles(name):
    assert _clip(name).roles == CLIPS[name][2]


@pytest.mark.parametrize("name", list(CLIPS))
def test_real_clip_body_is_upright_and_human_sized(name):
    m = _clip(name)
    h = _role_heights(m)
    head, pelvis = np.median(h["head"]), np.median(h["root"])
    # CMU's "Head" joint sits at the base of the skull (about 0.8 of stature): subject 35's is
    # about 1.39 m above the lowest foot joint, subject 131's (a smaller person) about 1.24 m.
    assert 1.15 < head < 2.0
    assert 0.75 < pelvis < 1.15
    # z is up: the head is above the pelvis in every frame, and the hands below the head
    assert (h["head"] > h["root"] + 0.25).all()
    assert np.median(h["left_hand"]) < head and np.median(h["right_hand"]) < head
    # both clips walk: the pelvis travels more than a metre horizontally, and the floor (the
    # lowest joint) stays level within a few centimetres
    x, _ = body_fk(m.body)
    tr = m.body.root_translation
    assert np.linalg.norm(tr[-1, :2] - tr[0, :2]) > 1.0
    low = x[:, :, 2].min(axis=1)
    assert np.percentile(low, 95) - np.percentile(low, 5) < 0.08


def test_real_clip_head_height_standing():
    # 35_01 starts with a reference T-pose, standing straight: the head joint stands between
    # 1.4 and 2.0 m above the lowest foot joint, and both hands are below the head
    h = _role_heights(_clip("35_01.bvh"))
    assert 1.4 <= h["head"][0] <= 2.0
    assert h["left_hand"][0] < h["head"][0] and h["right_hand"][0] < h["head"][0]


def test_real_clip_t_pose_faces_plus_x():
    # the first frame of 35_01 is a reference T-pose: arms spread along y, the left hand on +y
    m = _clip("35_01.bvh")
    x, _ = body_fk(m.body)
    b = m.body
    left = x[0, b.joint_index("LeftHand")] - x[0, 0]
    right = x[0, b.joint_index("RightHand")] - x[0, 0]
    assert left[1] > 0.5 and right[1] < -0.5
    assert abs(left[0]) < 0.15 and abs(right[0]) < 0.15
    # toes point forward (+x) from the ankles
    for foot, toe in (("LeftFoot", "LeftToeBase"), ("RightFoot", "RightToeBase")):
        assert x[0, b.joint_index(toe), 0] > x[0, b.joint_index(foot), 0] + 0.05


def test_real_clip_explicit_scale_overrides():
    path = CMU / "35_01.bvh"
    if not path.is_file():
        pytest.skip(f"real CMU clip {path} is not available (shared data not mounted)")
    auto = _clip("35_01.bvh")
    raw = read_bvh(path, scale=1.0)
    assert raw.scale == 1.0
    np.testing.assert_allclose(raw.body.offsets * 0.0564, auto.body.offsets, rtol=1e-12)
    np.testing.assert_allclose(raw.body.root_translation * 0.0564, auto.body.root_translation,
                               rtol=1e-12)
    np.testing.assert_allclose(raw.body.local_rotvec, auto.body.local_rotvec)


def test_real_clip_reads():
    path = CMU / "81_07.bvh"  # 1211 frames
    if not path.is_file():
        pytest.skip(f"real CMU clip {path} is not available (shared data not mounted)")
    m = read_bvh(path)
    assert m.body.n_frames == 1211


# ----------------------------------------------------------------------------- synthetic files
# Root with 6 channels in an unusual order (rotation sequence Y, X, Z intrinsic), a joint with
# XYZ and a joint with ZYX. z is up in this file (read with up="z"). Tab-indented; the tests
# below damage it line by line.
CHAIN = B.bvh_text(
    B.joint("hips", "1 0 0",
            B.joint("a", "0 0 1",
                    B.joint("b", "0 0 1", channels="Zrotation Yrotation Xrotation", end="0 0 0.5"),
                    channels="Xrotation Yrotation Zrotation"),
            channels="Yrotation Xposition Zposition Xrotation Yposition Zrotation"),
    0.04, ["90 2 3 0 4 0   90 90 0   90 0 0", "0 0 0 0 0 0   0 0 0   0 0 0"], indent="\t")
RY90 = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])


def _write(tmp_path: Path, text: str, name: str = "clip.bvh", newline: str = "\n") -> Path:
    p = tmp_path / name
    p.write_bytes(text.replace("\n", newline).encode())
    return p


def _roles3(names=("hips", "a", "b")):
    return {"root": names[0], "head": names[1], "left_hand": names[2], "right_hand": names[2]}


def test_chain_fk_by_hand(tmp_path):
    m = read_bvh(_write(tmp_path, CHAIN), scale=1.0, up="z", roles=_roles3())
    b = m.body
    assert b.joint_names == ("hips", "a", "b")  # the End Site is not a joint
    np.testing.assert_array_equal(b.parents, [-1, 0, 1])
    np.testing.assert_allclose(b.offsets, [[0, 0, 0], [0, 0, 1], [0, 0, 1]])
    np.testing.assert_allclose(b.t, [0.0, 0.04])
    assert m.frame_time == 0.04 and m.scale == 1.0
    # root: Yrotation 90 only; position = OFFSET (1,0,0) + (Xpos, Ypos, Zpos) = (2, 4, 3)
    np.testing.assert_allclose(b.root_translation, [[3, 4, 3], [1, 0, 0]])
    np.testing.assert_allclose(b.local_rotvec[0, 0], [0, np.pi / 2, 0], atol=1e-12)
    x, R = body_fk(b)
    # a = t + Ry90 (0,0,1) = (3,4,3) + (1,0,0)
    # R_a = Ry90 @ (Rx90 @ Ry90) (intrinsic X then Y) = [[0,1,0],[1,0,0],[0,0,-1]]
    # b = a + R_a (0,0,1) = (4,4,3) + (0,0,-1)
    # R_b = R_a @ Rz90 = [[1,0,0],[0,-1,0],[0,0,-1]]
    np.testing.assert_allclose(x[0], [[3, 4, 3], [4, 4, 3], [4, 4, 2]], atol=1e-12)
    np.testing.assert_allclose(R[0, 0], RY90, atol=1e-12)
    np.testing.assert_allclose(R[0, 1], [[0, 1, 0], [1, 0, 0], [0, 0, -1]], atol=1e-12)
    np.testing.assert_allclose(R[0, 2], [[1, 0, 0], [0, -1, 0], [0, 0, -1]], atol=1e-12)
    # frame 1 is the rest pose
    np.testing.assert_allclose(x[1], [[1, 0, 0], [1, 0, 1], [1, 0, 2]], atol=1e-12)
    np.testing.assert_allclose(b.local_rotvec[1], 0.0, atol=1e-12)


def test_channel_order_is_intrinsic_not_extrinsic(tmp_path):
    # joint a has "Xrotation Yrotation Zrotation" = 90, 90, 0: R = Rx90 @ Ry90 (intrinsic).
    m = read_bvh(_write(tmp_path, CHAIN), scale=1.0, up="z", roles=_roles3())
    Ra = rotvec_to_matrix(m.body.local_rotvec[0, 1])
    np.testing.assert_allclose(Ra, [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-12)
    # the extrinsic reading Ry90 @ Rx90 would be [[0,1,0],[0,0,-1],[-1,0,0]]
    assert not np.allclose(Ra, [[0, 1, 0], [0, 0, -1], [-1, 0, 0]], atol=1e-6)


# y-up file: root yawed 90 deg about the file's y; "up" child above the root, "nose" in front.
YUP = B.bvh_text(
    B.joint("root", "0 0 0",
            B.joint("up", "0 1 0", channels="Zrotation Yrotation Xrotation", end="0 0.2 0"),
            B.joint("nose", "0 0 1", channels="Zrotation Yrotation Xrotation"),
            channels="Xposition Yposition Zposition Zrotation Yrotation Xrotation"),
    0.5, ["1 2 3 0 90 0 0 0 0 0 0 0", "1 2 3 0 0 0 0 0 0 0 0 0"])


def test_y_up_converts_to_z_up(tmp_path):
    roles = {"root": "root", "head": "up", "left_hand": "nose", "right_hand": "nose"}
    m = read_bvh(_write(tmp_path, YUP), scale=1.0, up="y", roles=roles)
    b = m.body
    # ours = (bvh_z, bvh_x, bvh_y)
    np.testing.assert_allclose(b.offsets, [[0, 0, 0], [0, 0, 1], [1, 0, 0]], atol=1e-12)
    np.testing.assert_allclose(b.root_translation, [[3, 1, 2], [3, 1, 2]], atol=1e-12)
    # a yaw about the file's y becomes a yaw about our z
    np.testing.assert_allclose(b.local_rotvec[0, 0], [0, 0, np.pi / 2], atol=1e-12)
    x, _ = body_fk(b)
    # rest (frame 1): nose in front (+x), up above (+z)
    np.testing.assert_allclose(x[1], [[3, 1, 2], [3, 1, 3], [4, 1, 2]], atol=1e-12)
    # yawed 90 deg to the left: the nose points along +y
    np.testing.assert_allclose(x[0], [[3, 1, 2], [3, 1, 3], [3, 2, 2]], atol=1e-12)
    # up="z" keeps the file's axes
    mz = read_bvh(tmp_path / "clip.bvh", scale=1.0, up="z", roles=roles)
    np.testing.assert_allclose(mz.body.offsets[1], [0, 1, 0])
    np.testing.assert_allclose(mz.body.root_translation[0], [1, 2, 3])


def test_bad_arguments(tmp_path):
    p = _write(tmp_path, CHAIN)
    with pytest.raises(ConfigError, match="--up: expected y or z"):
        read_bvh(p, up="x")
    with pytest.raises(ConfigError, match="--opt scale: expected a positive number"):
        read_bvh(p, scale=0.0)


def test_line_endings_and_whitespace(tmp_path):
    ref = read_bvh(_write(tmp_path, CHAIN, "lf.bvh"), scale=1.0, up="z", roles=_roles3())
    lines = CHAIN.split("\n")
    variants = {
        "crlf.bvh": CHAIN.replace("\n", "\r\n"),
        "cr.bvh": CHAIN.replace("\n", "\r"),
        # CRLF on most lines, bare LF on ROOT, Frames, Frame Time and the first motion line
        "mixed.bvh": "".join(ln + ("\n" if k in (1, 21, 22, 23) else "\r\n")
                             for k, ln in enumerate(lines[:-1])),
        "spaces.bvh": CHAIN.replace("\t", "  ").replace("   ", " \t "),
        "no_final_newline.bvh": CHAIN.rstrip("\n"),
        "blank_lines.bvh": CHAIN.replace("{\n", "{\n\n").replace("Frame Time: 0.04\n",
                                                                 "Frame Time: 0.04\n\n") + "\n\n",
    }
    assert lines[1].startswith("ROOT") and lines[21] == "Frames: 2" and lines[23].startswith("90")
    for name, text in variants.items():
        p = tmp_path / name
        p.write_bytes(text.encode())
        m = read_bvh(p, scale=1.0, up="z", roles=_roles3())
        assert m.body.joint_names == ref.body.joint_names, name
        np.testing.assert_allclose(m.body.local_rotvec, ref.body.local_rotvec, err_msg=name)
        np.testing.assert_allclose(m.body.root_translation, ref.body.root_translation,
                                   err_msg=name)
        np.testing.assert_allclose(m.body.offsets, ref.body.offsets, err_msg=name)


def test_braces_on_the_name_line_and_lowercase_keywords(tmp_path):
    text = ("hierarchy\nroot hips {\n offset 1 0 0\n channels 6 Yrotation Xposition Zposition "
            "Xrotation Yposition Zrotation\n joint a { offset 0 0 1 channels 3 Xrotation "
            "Yrotation Zrotation\n  joint b { offset 0 0 1\n channels 3 zrotation yrotation "
            "xrotation\n end site { offset 0 0 0.5 } } }\n}\nmotion\nframes: 2\nframe time: 0.04\n"
            + "\n".join(CHAIN.split("\n")[-3:]))
    ref = read_bvh(_write(tmp_path, CHAIN, "ref.bvh"), scale=1.0, up="z", roles=_roles3())
    m = read_bvh(_write(tmp_path, text), scale=1.0, up="z", roles=_roles3())
    np.testing.assert_allclose(m.body.local_rotvec, ref.body.local_rotvec)
    np.testing.assert_allclose(m.body.root_translation, ref.body.root_translation)


def test_non_root_position_channels_warn_and_use_offsets(tmp_path, caplog):
    text = CHAIN.replace("\t\tCHANNELS 3 Xrotation Yrotation Zrotation",
                         "\t\tCHANNELS 6 Xposition Xrotation Yposition Yrotation Zposition Zrotation")
    text = text.replace("90 90 0   90 0 0\n", "5 90 6 90 7 0   90 0 0\n")
    text = text.replace("0 0 0   0 0 0\n", "5 0 6 0 7 0   0 0 0\n")
    with caplog.at_level(logging.WARNING, logger="hops_graph.io.bvh"):
        m = read_bvh(_write(tmp_path, text), scale=1.0, up="z", roles=_roles3())
    assert any("position channels" in r.getMessage() and "(a)" in r.getMessage()
               for r in caplog.records)
    ref = read_bvh(_write(tmp_path, CHAIN, "ref.bvh"), scale=1.0, up="z", roles=_roles3())
    np.testing.assert_allclose(m.body.offsets, ref.body.offsets)
    np.testing.assert_allclose(m.body.local_rotvec, ref.body.local_rotvec, atol=1e-12)
    np.testing.assert_allclose(m.body.root_translation, ref.body.root_translation)


def test_root_without_position_channels_and_partial_rotations(tmp_path):
    # the root has rotations only (its OFFSET is the translation); joint a rotates about y only
    text = """HIERARCHY
ROOT hips
{
OFFSET 0 0 2
CHANNELS 1 Zrotation
JOINT a
{
OFFSET 1 0 0
CHANNELS 2 Yrotation Xrotation
End Site
{
OFFSET 1 0 0
}
}
}
MOTION
Frames: 1
Frame Time: 0.01
90 -90 0
"""
    m = read_bvh(_write(tmp_path, text), scale=1.0, up="z",
                 roles={"root": "hips", "head": "a", "left_hand": "a", "right_hand": "a"})
    np.testing.assert_allclose(m.body.root_translation, [[0, 0, 2]])
    np.testing.assert_allclose(m.body.local_rotvec[0], [[0, 0, np.pi / 2], [0, -np.pi / 2, 0]],
                               atol=1e-12)
    x, _ = body_fk(m.body)
    np.testing.assert_allclose(x[0], [[0, 0, 2], [0, 1, 2]], atol=1e-12)


def test_more_than_three_rotation_channels_compose_in_order(tmp_path):
    text = """HIERARCHY
ROOT r
{
OFFSET 0 0 0
CHANNELS 5 Zrotation Zrotation Xrotation Yrotation Xrotation
}
MOTION
Frames: 1
Frame Time: 0.01
30 60 90 90 -90
"""
    m = read_bvh(_write(tmp_path, text), scale=1.0, up="z",
                 roles={"root": "r", "head": "r", "left_hand": "r", "right_hand": "r"})
    # Rz(30) Rz(60) = Rz(90); Rx(90) Ry(90) Rx(-90) is a 90 deg turn about Rx(90) e_y = e_z,
    # so the product is Rz(90) Rz(90) = Rz(180)
    np.testing.assert_allclose(rotvec_to_matrix(m.body.local_rotvec[0, 0]),
                               [[-1, 0, 0], [0, -1, 0], [0, 0, 1]], atol=1e-12)


# ----------------------------------------------------------------------------- units
def _stick(height_units: float, names=("Hips", "Head", "LeftHand", "RightHand")) -> str:
    """A y-up stick body of the given stature in file units (joints span 0.9 of it)."""
    u = height_units
    root, head, lh, rh = names
    return f"""HIERARCHY
ROOT {root}
{{
OFFSET 0 0 0
CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
JOINT LeftFoot
{{
OFFSET {0.05 * u} {-0.5 * u} 0
CHANNELS 3 Zrotation Yrotation Xrotation
}}
JOINT {head}
{{
OFFSET 0 {0.4 * u} 0
CHANNELS 3 Zrotation Yrotation Xrotation
}}
JOINT {lh}
{{
OFFSET {0.4 * u} {0.3 * u} 0
CHANNELS 3 Zrotation Yrotation Xrotation
}}
JOINT {rh}
{{
OFFSET {-0.4 * u} {0.3 * u} 0
CHANNELS 3 Zrotation Yrotation Xrotation
}}
}}
MOTION
Frames: 2
Frame Time: 0.0166667
0 {0.5 * u} 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
0 {0.5 * u} 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
"""


@pytest.mark.parametrize("stature_m,unit", [(1.75, 1.0), (1.60, 0.01), (1.80, 0.0254),
                                            (1.70, 0.0564), (1.30, 0.01), (2.1, 1.0)])
def test_automatic_scale(tmp_path, stature_m, unit):
    m = read_bvh(_write(tmp_path, _stick(stature_m / unit)))
    assert m.scale == unit
    x, _ = body_fk(m.body)
    height = x[0, :, 2].max() - x[0, :, 2].min()
    np.testing.assert_allclose(height, 0.9 * stature_m, rtol=1e-6)


def test_explicit_scale_overrides_automatic(tmp_path):
    p = _write(tmp_path, _stick(170.0))
    assert read_bvh(p).scale == 0.01
    m = read_bvh(p, scale=0.001)
    assert m.scale == 0.001
    np.testing.assert_allclose(m.body.root_translation[0], [0, 0, 0.085])


def test_choose_scale_rule():
    assert choose_scale([1.7]) == 1.0
    assert choose_scale([170.0]) == 0.01
    assert choose_scale([67.0]) == 0.0254
    assert choose_scale([30.0]) == 0.0564
    # the rest-pose estimate is implausible for every unit: the motion's estimate decides
    assert choose_scale([0.2, 1.6]) == 1.0
    # nothing plausible: the closest to a typical stature
    assert choose_scale([400.0]) == 0.01  # 4 m is the least implausible
    assert choose_scale([0.0, float("nan")]) == 1.0


# ----------------------------------------------------------------------------- roles
@pytest.mark.parametrize("names,want", [
    (("Hips", "Head", "LeftHand", "RightHand"), ("Hips", "Head", "LeftHand", "RightHand")),
    (("Hips", "Head", "LeftWrist", "RightWrist", "lhand", "rhand"),
     ("Hips", "Head", "LeftWrist", "RightWrist")),
    (("hips", "HEAD", "lhand", "rhand"), ("hips", "HEAD", "lhand", "rhand")),
    (("pelvis", "head", "left_wrist", "right_wrist", "left_hand", "right_hand"),
     ("pelvis", "head", "left_wrist", "right_wrist")),
    (("mixamorig:Hips", "mixamorig:Head", "mixamorig:LeftHand", "mixamorig:RightHand"),
     ("mixamorig:Hips", "mixamorig:Head", "mixamorig:LeftHand", "mixamorig:RightHand")),
    (("root", "neck_01", "hand_l", "hand_r"), ("root", "neck_01", "hand_l", "hand_r")),
    (("Hips", "Neck", "L_Wrist", "R_Wrist"), ("Hips", "Neck", "L_Wrist", "R_Wrist")),
])
def test_find_roles_by_name(names, want):
    parents = np.array([-1] + [0] * (len(names) - 1))
    got = find_roles(names, parents, "x.bvh")
    assert (got["root"], got["head"], got["left_hand"], got["right_hand"]) == want


def test_find_roles_ignores_hand_parts_and_other_names():
    # LeftHandIndex1 / LeftFingerBase are not hands; "Head" beats "Neck"
    names = ("Hips", "Neck", "Head", "LeftFingerBase", "LeftHandIndex1", "LeftHand", "RightHand")
    got = find_roles(names, np.array([-1, 0, 1, 0, 3, 0, 0]), "x.bvh")
    assert got == {"root": "Hips", "head": "Head", "left_hand": "LeftHand",
                   "right_hand": "RightHand"}


def test_missing_role_raises_naming_file_and_role(tmp_path):
    p = _write(tmp_path, _stick(1.7, names=("Hips", "Head", "LeftPaw", "RightHand")))
    with pytest.raises(CaptureError, match="left_hand") as e:
        read_bvh(p)
    assert str(p) in str(e.value)
    # the override fixes it
    m = read_bvh(p, roles={"left_hand": "LeftPaw"})
    assert m.roles == {"root": "Hips", "head": "Head", "left_hand": "LeftPaw",
                       "right_hand": "RightHand"}


def test_bad_role_override_raises(tmp_path):
    p = _write(tmp_path, _stick(1.7))
    with pytest.raises(CaptureError, match="Nope"):
        read_bvh(p, roles={"head": "Nope"})
    with pytest.raises(CaptureError, match="pelvis_role"):
        read_bvh(p, roles={"pelvis_role": "Hips"})


# ----------------------------------------------------------------------------- malformed files
def _line_of(text: str, needle: str) -> int:
    return next(k + 1 for k, ln in enumerate(text.split("\n")) if needle in ln)


def _replace_line(text: str, needle: str, new: str) -> str:
    return "\n".join(new if needle in ln else ln for ln in text.split("\n"))


def _bad_cases():
    lines = CHAIN.split("\n")
    n = len(lines)  # the text ends with "\n": lines[-1] == ""
    first, second = n - 2, n - 1  # 1-based lines of the two frame lines
    return {
        "missing_motion": ("\n".join(lines[:20]) + "\n", 21, "MOTION"),
        "too_few_values": (_replace_line(CHAIN, "90 2 3", "90 2 3 0 4 0 90 90 0 90 0"),
                           first, "expected 12 values"),
        "too_many_values": (_replace_line(CHAIN, "0 0 0 0 0 0   0 0 0", "0 " * 13),
                            second, "expected 12 values"),
        "non_numeric": (CHAIN.replace("90 2 3 0 4 0", "90 2 abc 0 4 0"), first, "abc"),
        "nan_value": (CHAIN.replace("90 2 3 0 4 0", "90 2 nan 0 4 0"), first, "not finite"),
        "unknown_channel": (CHAIN.replace("Xrotation Yrotation Zrotation", "Xrotation Wrotation Zrotation"),
                            _line_of(CHAIN, "Xrotation Yrotation Zrotation"), "Wrotation"),
        "channel_count": (CHAIN.replace("CHANNELS 3 Xrotation", "CHANNELS 4 Xrotation"),
                          _line_of(CHAIN, "CHANNELS 3 Xrotation"), "CHANNELS 4"),
        "frames_not_integer": (CHAIN.replace("Frames: 2", "Frames: two"),
                               _line_of(CHAIN, "Frames:"), "Frames"),
        "frames_zero": (CHAIN.replace("Frames: 2", "Frames: 0"), _line_of(CHAIN, "Frames:"),
                        "Frames"),
        "frames_too_many": (CHAIN.replace("Frames: 2", "Frames: 3"), second, "Frames: 3"),
        "frames_too_few": (CHAIN.replace("Frames: 2", "Frames: 1"), second, "Frames: 1"),
        "frames_missing": (CHAIN.replace("Frames: 2\n", ""), _line_of(CHAIN, "Frames:"),
                           "Frames"),
        "frame_time_bad": (CHAIN.replace("Frame Time: 0.04", "Frame Time: -1"),
                           _line_of(CHAIN, "Frame Time"), "Frame Time"),
        "offset_not_number": (CHAIN.replace("OFFSET 1 0 0", "OFFSET 1 x 0"), 4, "OFFSET"),
        "no_offset": (CHAIN.replace("\t\t\tOFFSET 0 0 1\n", ""), _line_of(CHAIN, "JOINT b"),
                      "OFFSET"),
        "unclosed_brace": ("\n".join(lines[:18]) + "\nMOTION\nFrames: 1\nFrame Time: 0.1\n"
                           + lines[first - 1] + "\n", 19, "HIERARCHY ends early"),
        "stray_token": (CHAIN.replace("\tJOINT a", "\tJUNK\n\tJOINT a"), 6, "JUNK"),
        "no_hierarchy": (CHAIN.replace("HIERARCHY", "HEIRARCHY"), 1, "HIERARCHY"),
        "second_root": (CHAIN.replace("MOTION", "ROOT other\n{\nOFFSET 0 0 0\n}\nMOTION"), 21,
                        "second ROOT"),
        "duplicate_name": (CHAIN.replace("JOINT b", "JOINT a"), _line_of(CHAIN, "JOINT b"),
                           "repeats"),
        "nameless_joint": (CHAIN.replace("JOINT b", "JOINT"), _line_of(CHAIN, "JOINT b"),
                           "no name"),
    }


@pytest.mark.parametrize("case", list(_bad_cases()))
def test_malformed_file_names_file_and_line(tmp_path, case):
    text, line, what = _bad_cases()[case]
    p = _write(tmp_path, text, f"{case}.bvh")
    with pytest.raises(CaptureError) as e:
        read_bvh(p, scale=1.0, up="z", roles=_roles3())
    msg = str(e.value)
    assert str(p) in msg and e.value.file == str(p)
    assert re.search(rf"\bline {line}\b", msg), f"{case}: expected line {line} in: {msg}"
    assert what in msg, f"{case}: expected {what!r} in: {msg}"


def test_malformed_frame_line_also_names_the_frame(tmp_path):
    p = _write(tmp_path, CHAIN.replace("0 0 0 0 0 0   0 0 0   0 0 0", "0 0 0 0 0 0   0 0 0   0 0"))
    with pytest.raises(CaptureError) as e:
        read_bvh(p, scale=1.0, up="z", roles=_roles3())
    assert e.value.frame == 1


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(CaptureError, match="no such BVH file") as e:
        read_bvh(tmp_path / "absent.bvh")
    assert "absent.bvh" in str(e.value)
    with pytest.raises(CaptureError, match="is not a file"):
        read_bvh(tmp_path)
    empty = _write(tmp_path, "", "empty.bvh")
    with pytest.raises(CaptureError, match=r"empty\.bvh: line 1"):
        read_bvh(empty)
    binary = tmp_path / "binary.bvh"
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(CaptureError, match="line"):
        read_bvh(binary)


# ----------------------------------------------------------------------------- cross-check
def _elementary(axis: str, deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return {"X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def _naive_bvh_positions(path: Path, frames: list[int]) -> tuple[list[str], np.ndarray]:
    """World joint positions in the file's own axes and units, the textbook way: a stack of
    4x4 transforms, translate(offset) then the rotation channels multiplied in listed order."""
    tokens = path.read_text().split()
    assert tokens[0] == "HIERARCHY"
    k = 1
    names, parents, offsets, chans, stack = [], [], [], [], []
    while tokens[k] != "MOTION":
        t = tokens[k]
        if t in ("ROOT", "JOINT"):
            names.append(tokens[k + 1])
            parents.append(stack[-1] if stack else -1)
            k += 2
        elif t == "End":
            names.append(None)  # an End Site
            parents.append(stack[-1])
            k += 2
        elif t == "{":
            stack.append(len(names) - 1)
            k += 1
        elif t == "}":
            stack.pop()
            k += 1
        elif t == "OFFSET":
            offsets.append([float(v) for v in tokens[k + 1:k + 4]])
            k += 4
        elif t == "CHANNELS":
            n = int(tokens[k + 1])
            chans.append((len(names) - 1, tokens[k + 2:k + 2 + n]))
            k += 2 + n
        else:
            raise AssertionError(t)
    n_frames = int(tokens[k + 2])
    values = np.array(tokens[k + 6:], dtype=float).reshape(n_frames, -1)
    out = []
    for f in frames:
        col = 0
        local = [np.eye(4) for _ in names]
        for j in range(len(names)):
            local[j][:3, 3] = offsets[j]
        for j, ch in chans:
            R = np.eye(3)
            for c in ch:
                v = values[f, col]
                col += 1
                if c.endswith("position"):
                    local[j][:3, 3]["XYZ".index(c[0])] += v
                else:
                    R = R @ _elementary(c[0], v)
            local[j][:3, :3] = R
        world = []
        for j in range(len(names)):
            world.append(local[j] if parents[j] < 0 else world[parents[j]] @ local[j])
        out.append([w[:3, 3] for w, nm in zip(world, names) if nm is not None])
    return [nm for nm in names if nm is not None], np.array(out)


@pytest.mark.parametrize("name", list(CLIPS))
def test_real_clip_matches_textbook_bvh_forward_kinematics(name):
    m = _clip(name)
    frames = [0, 100, 358]
    names, x_file = _naive_bvh_positions(CMU / name, frames)
    assert tuple(names) == m.body.joint_names
    x, _ = body_fk(m.body)
    # ours = C @ file * scale, with ours = (file_z, file_x, file_y)
    want = x_file[..., [2, 0, 1]] * m.scale
    np.testing.assert_allclose(x[frames], want, atol=1e-9)
