"""Bounded inputs (issue 10): every bomb, absurd option and malformed file the importers, the BVH
reader, the config loader and the simulator are given becomes one HopsError line (CLI: exit 2,
no traceback), within seconds, without allocating what the input asks for.

Bombs run in a child process under ``RLIMIT_AS`` (the imports alone need about 1.2 GiB of
address space: numpy, scipy, open3d, trimesh), so a regression fails the test instead of
filling the machine.
"""
from __future__ import annotations

import gzip
import json
import pickle
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import numpy as np
import pytest

import builders as B
from hops_graph import config as cfgmod
from hops_graph.io.bvh import read_bvh
from hops_graph.core.capture import read_capture
from hops_graph.cli import main
from hops_graph.errors import CaptureError, ConfigError, HopsError
from hops_graph.io import importers as imp
from hops_graph.io.safe_pickle import load_pickle

#: Address space allowed to the child that opens the bombs, bytes.
CHILD_AS_BYTES = int(1.5 * 1024**3)


# ----------------------------------------------------------------------------- helpers
def _cli(capsys, *argv: str) -> tuple[int, str]:
    rc = main(list(argv))
    err = capsys.readouterr().err
    return rc, err


def _one_error_line(rc: int, err: str, *words: str) -> str:
    assert rc == 2, err
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if "error:" in ln]
    assert len(lines) == 1, err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


# ----------------------------------------------------------------------------- bombs (child process)
CHILD = textwrap.dedent("""
    import io, json, resource, sys, time
    from contextlib import redirect_stderr
    resource.setrlimit(resource.RLIMIT_AS, ({limit}, {limit}))
    from hops_graph.cli import main
    out = []
    for argv in json.loads(sys.argv[1]):
        err = io.StringIO()
        t = time.perf_counter()
        with redirect_stderr(err):
            rc = main(argv)
        out.append({{"rc": rc, "err": err.getvalue(), "s": time.perf_counter() - t}})
    print(json.dumps(out))
""")


def _bomb_files(d: Path) -> dict[str, list[str]]:
    """The bombs, each as the argv of an import that opens it."""
    body = B.bvh(d / "body.bvh")
    # 1. a 2 KB pickle of a list nested 25 deep and 10 wide through the memo: 10^25 numbers
    nested = [0.0] * 10
    for _ in range(24):
        nested = [nested] * 10
    with open(d / "shared.pkl", "wb") as f:
        pickle.dump({"poses": nested, "transes": [[0.0, 0.0, 0.0]]}, f, protocol=4)
    assert (d / "shared.pkl").stat().st_size < 2048
    # 2. a 1 MB pickle of a tuple nested 10^6 deep used as a dict key (hashing it overflows the C stack)
    (d / "deep.pkl").write_bytes(b"\x80\x04}" + b")" + b"\x85" * 1_000_000 + b"K\x01s.")
    # 3. bytes(2**31) called by the pickle
    (d / "alloc.pkl").write_bytes(b"c__builtin__\nbytes\n(J\x00\x00\x00\x7ftR.")  # bytes(0x7f000000)
    # 4. numpy asked for an array of 10^18 elements
    (d / "ndarray.pkl").write_bytes(b"\x80\x02cnumpy\nndarray\n(J\x00\xca\x9a\x3bJ\x00\xca\x9a\x3b\x86tR.")
    # 5. a gzip CSV of ~1 MB that unpacks to 1 GB (gzip members concatenated)
    mps = d / "mps"
    mps.mkdir()
    B.points_gz_bomb(mps / "global_points.csv.gz")
    # 6. an npz whose poses header claims (10^9, 72) float64 (576 GB)
    with zipfile.ZipFile(d / "huge.npz", "w") as z:
        hdr = B.npy_header((10**9, 72))
        z.writestr("poses.npy", hdr + b"\0" * 64)
        z.writestr("trans.npy", B.npy(np.zeros((1, 3))))
        z.writestr("mocap_framerate.npy", B.npy(np.array(60.0)))
    out = str(d / "cap")
    return {
        "shared": ["import", "hps", str(d / "shared.pkl"), "--out", out],
        "deep": ["import", "hps", str(d / "deep.pkl"), "--out", out],
        "alloc": ["import", "hps", str(d / "alloc.pkl"), "--out", out],
        "ndarray": ["import", "hps", str(d / "ndarray.pkl"), "--out", out],
        "gzip": ["import", "aria", str(mps / "global_points.csv.gz"), "--body", str(body), "--opt", "scale=0.01",
                 "--out", out],
        "npz": ["import", "amass", str(d / "huge.npz"), "--out", out],
    }


def test_bombs_are_refused_under_a_memory_limit(tmp_path):
    cases = _bomb_files(tmp_path)
    names = list(cases)
    script = CHILD.format(limit=CHILD_AS_BYTES)
    p = subprocess.run([sys.executable, "-c", script, json.dumps([cases[n] for n in names])],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    results = dict(zip(names, json.loads(p.stdout.strip().splitlines()[-1])))
    expect = {"shared": ("shared.pkl", "key 'poses'", "MAX_ARRAY_ELEMENTS"),
              "deep": ("deep.pkl", "nested deeper than 32 levels", "MAX_NESTING_DEPTH"),
              "alloc": ("alloc.pkl", "MAX_ARRAY_ELEMENTS"),
              "ndarray": ("ndarray.pkl", "an array of 1e+18 elements", "MAX_ARRAY_ELEMENTS"),
              "gzip": ("global_points.csv.gz", "decompression bomb", "MAX_COMPRESSION_RATIO"),
              "npz": ("huge.npz", "key 'poses'", "MAX_ARRAY_ELEMENTS")}
    for name, words in expect.items():
        r = results[name]
        _one_error_line(r["rc"], r["err"], *words)
        assert "MemoryError" not in r["err"] and "too large" not in r["err"], r["err"]
        assert r["s"] < 30, (name, r["s"])
    assert not (tmp_path / "cap").exists()


def test_pickle_structure_checks_in_process(tmp_path):
    a = [1.0]
    a.append(a)
    with open(tmp_path / "cycle.pkl", "wb") as f:
        pickle.dump({"poses": a}, f)
    with pytest.raises(CaptureError, match="contains itself"):
        load_pickle(tmp_path / "cycle.pkl")
    deep = 0.0
    for _ in range(40):
        deep = [deep]
    with open(tmp_path / "deeplist.pkl", "wb") as f:
        pickle.dump({"poses": deep}, f)
    with pytest.raises(CaptureError, match="MAX_NESTING_DEPTH"):
        load_pickle(tmp_path / "deeplist.pkl")
    with open(tmp_path / "codec.pkl", "wb") as f:
        f.write(b"c_codecs\nencode\n(X\x01\x00\x00\x00aX\x04\x00\x00\x00zlibtR.")
    with pytest.raises(CaptureError, match="refuses to load"):
        load_pickle(tmp_path / "codec.pkl")
    # real pickles of arrays still load (protocols 2 and 5)
    for proto in (2, 5):
        p = tmp_path / f"ok{proto}.pkl"
        with open(p, "wb") as f:
            pickle.dump({"poses": np.zeros((4, 72)), "transes": [[0.0, 0.0, 0.0]] * 4}, f, protocol=proto)
        assert load_pickle(p)["poses"].shape == (4, 72)


# ----------------------------------------------------------------------------- rates, durations, frames
def test_import_rates_are_checked_before_allocating(tmp_path, capsys):
    mps = tmp_path / "mps"
    mps.mkdir()
    B.aria_csv(mps / "closed_loop_trajectory.csv", n=50)
    body = B.bvh(tmp_path / "body.bvh")
    rc, err = _cli(capsys, "import", "aria", str(mps), "--body", str(body), "--camera-rate-hz", "1e12",
                   "--out", str(tmp_path / "cap"))
    _one_error_line(rc, err, "--camera-rate-hz: rate 1e+12 Hz is outside 1 to 10000 Hz")
    pk = B.hps_pickle(tmp_path / "m.pkl")
    rc, err = _cli(capsys, "import", "hps", str(pk), "--rate-hz", "0", "--out", str(tmp_path / "cap"))
    _one_error_line(rc, err, "--rate-hz: rate 0 Hz is outside 1 to 10000 Hz")
    with pytest.raises(ConfigError, match="--camera-rate-hz: rate must be a number in Hz"):
        imp.import_capture("hps", [pk], tmp_path / "cap", camera_rate_hz="fast")
    # a file's own rate and duration
    with pytest.raises(CaptureError, match=r"a\.npz: key 'mocap_framerate': frame rate 1e\+06 Hz is outside"):
        imp.read_amass(B.amass(tmp_path / "a.npz", mocap_framerate=1e6))
    with pytest.raises(CaptureError, match=r"100000 frames at 1 Hz last 100000 s, more than the limit of 86400 s"):
        imp._frame_times(tmp_path / "b.npz", 100_000, 1.0)
    p = tmp_path / "long.bvh"
    p.write_text(B.HANDS_BVH_HEAD + "Frames: 20000000\nFrame Time: 0.01\n0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n")
    with pytest.raises(CaptureError, match=r"long\.bvh: line \d+: Frames: 20000000 is more than the limit"):
        read_bvh(p)
    # subsampling a long trajectory at a high rate is refused by its frame count
    with pytest.raises(CaptureError, match="MAX_FRAMES"):
        imp._subsample(np.array([0.0, 80_000.0]), 10_000.0, tmp_path / "t.csv")


def test_simulate_limits(tmp_path, capsys):
    rc, err = _cli(capsys, "simulate", "--set", "scenario.long_walk_duration_s=1e7", "--out", str(tmp_path / "s"))
    _one_error_line(rc, err, "config key 'scenario.long_walk_duration_s' must lie in [30, 3600] s")
    rc, err = _cli(capsys, "simulate", "--seed", "-1", "--out", str(tmp_path / "s"))
    _one_error_line(rc, err, "--seed: expected an integer from 0 to 4294967295, got -1")
    tum = B.tum(tmp_path / "walk.txt", n=100)
    rc, err = _cli(capsys, "simulate", "--truth", f"tum:{tum}", "--scenario", "open-door", "--out", str(tmp_path / "s"))
    _one_error_line(rc, err, "--truth", "cart-pushing")
    assert not (tmp_path / "s").exists()
    for bad in ("sensors.camera.rate_hz=1e12", "sensors.camera.blank_max_s=1e9", "scenario.stand_end_s=-1",
                "sensors.objects.n_visibility_points=100000000", "scenario.rate_hz=nan"):
        key = bad.split("=")[0]
        with pytest.raises(ConfigError, match=f"config key '{key}'"):
            from hops_graph.sim import SimConfig

            cfgmod.resolve(SimConfig(), None, [bad])
    from hops_graph.sim import simulate_to_folder
    from hops_graph.sim.api import _check_scenario

    assert _check_scenario(None, None) == "drag-chair" and _check_scenario(None, "tum:x") == "drag-chair"
    with pytest.raises(ConfigError, match="--truth drives its own cart-pushing scenario; --scenario push-table"):
        simulate_to_folder(tmp_path / "s", "push-table", 0, head_truth="tum:x")
    one = tmp_path / "one.txt"
    one.write_text("1311868163.8697 0 0 0 0 0 0 1\n")
    with pytest.raises(CaptureError, match=r"one\.txt: holds 1 pose over 0 s; --truth needs a trajectory of at least"):
        simulate_to_folder(tmp_path / "s", None, 0, head_truth=f"tum:{one}")
    with pytest.raises(CaptureError, match=r"nope\.txt: no such TUM trajectory file"):
        simulate_to_folder(tmp_path / "s", None, 0, head_truth=f"tum:{tmp_path / 'nope.txt'}")
    with pytest.raises(ConfigError, match="--seed"):
        simulate_to_folder(tmp_path / "s", None, 2**32)
    from hops_graph.sim.scenarios import ScenarioConfig, build_truth

    with pytest.raises(ConfigError, match="MAX_SIM_FRAMES"):
        build_truth("long-walk", 0, ScenarioConfig(rate_hz=1000.0, long_walk_duration_s=3600.0))


# ----------------------------------------------------------------------------- deep JSON, BVH, config
def test_deeply_nested_json_is_one_error(tmp_path, capsys):
    deep = "[" * 200_000 + "]" * 200_000
    cam = tmp_path / "cam.json"
    cam.write_text('{"0": ' + deep + "}")
    pk = B.hps_pickle(tmp_path / "m.pkl")
    rc, err = _cli(capsys, "import", "hps", str(pk), str(cam), "--out", str(tmp_path / "cap"))
    _one_error_line(rc, err, "cam.json: is nested deeper than 32 levels")
    for reader in (imp.read_ireplica_object, imp.read_ireplica_motion, imp.read_hps_camera):
        p = tmp_path / "ir.json"
        p.write_text(deep)
        with pytest.raises(CaptureError, match=r"ir\.json: is nested deeper than 32 levels"):
            reader(p)
    p.write_text("[" * 40 + "]" * 40)  # parseable, but deeper than the limit
    with pytest.raises(CaptureError, match="nested deeper than 32"):
        imp.read_ireplica_motion(p)
    p.write_text("[1" + "0" * 5000 + "]")  # an integer Python refuses to parse
    with pytest.raises(CaptureError, match=r"ir\.json: is not valid JSON"):
        imp.read_ireplica_motion(p)


def test_bvh_nesting_and_joint_limits(tmp_path, capsys):
    p = B.deep_bvh(tmp_path / "deep.bvh", 5000)
    rc, err = _cli(capsys, "import", "bvh", str(p), "--out", str(tmp_path / "cap"))
    _one_error_line(rc, err, "deep.bvh: line ", "joints nested deeper than 128 levels")
    lines = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    for i in range(1, 1200):
        lines += [f"JOINT J{i}", "{", "OFFSET 0 1 0", "}"]
    lines += ["}", "MOTION", "Frames: 1", "Frame Time: 0.1", "0 0 0"]
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(CaptureError, match=r"deep\.bvh: line \d+: more than 1000 joints"):
        read_bvh(p)


def test_config_files(tmp_path, capsys):
    binary = tmp_path / "bin.toml"
    binary.write_bytes(bytes(range(256)))
    rc, err = _cli(capsys, "simulate", "--config", str(binary), "--out", str(tmp_path / "s"))
    _one_error_line(rc, err, "bin.toml: is not a UTF-8 TOML file")
    bad = tmp_path / "bad.toml"
    bad.write_text("[scenario]\nrate_hz = = 30\n")
    rc, err = _cli(capsys, "simulate", "--config", str(bad), "--out", str(tmp_path / "s"))
    _one_error_line(rc, err, "bad.toml: line 2: cannot parse config (not valid TOML")
    with pytest.raises(ConfigError, match="is a folder"):
        cfgmod.load_file(tmp_path)
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 50_000 + "]" * 50_000 + "\n")
    with pytest.raises(ConfigError, match="deep.toml: cannot parse config: nested too deeply"):
        cfgmod.load_file(deep)
    js = tmp_path / "c.json"
    js.write_text("[1, 2]")
    with pytest.raises(ConfigError, match="must hold a table"):
        cfgmod.load_file(js)


# ----------------------------------------------------------------------------- malformed sources
def test_random_bytes_as_aria_csvs(tmp_path, capsys):
    rng = np.random.default_rng(7)
    mps = tmp_path / "mps"
    mps.mkdir()
    (mps / "closed_loop_trajectory.csv").write_bytes(rng.bytes(4000))
    body = B.bvh(tmp_path / "body.bvh")
    rc, err = _cli(capsys, "import", "aria", str(mps), "--body", str(body), "--out", str(tmp_path / "cap"))
    _one_error_line(rc, err, "closed_loop_trajectory.csv: is not UTF-8 text, so not an Aria trajectory CSV")
    (mps / "closed_loop_trajectory.csv").unlink()
    (mps / "global_points.csv.gz").write_bytes(rng.bytes(4000))
    rc, err = _cli(capsys, "import", "aria", str(mps), "--body", str(body), "--out", str(tmp_path / "cap"))
    _one_error_line(rc, err, "global_points.csv.gz: is not a readable gzip file")
    (mps / "global_points.csv.gz").write_bytes(gzip.compress(rng.bytes(4000)))
    with pytest.raises(CaptureError, match=r"global_points\.csv\.gz: "):
        imp.read_aria_points(mps / "global_points.csv.gz")


@pytest.mark.parametrize("opt, words", [
    ("scale=-1", "--opt scale: expected a number from 1e-06 to 1000 m per file unit, got -1"),
    ("scale=abc", "--opt scale: expected a number from 1e-06 to 1000 m per file unit, got 'abc'"),
    ("up=x", "--up: expected y or z"),
    ("height_m=-1", "--opt height_m: expected a number from 0.5 to 2.5 m"),
    ("height_m=tall", "--opt height_m: expected a number from 0.5 to 2.5 m (the body's height), got 'tall'"),
    ("align_clocks=maybe", "--opt align_clocks: expected true or false, got 'maybe'"),
    ("role.nose=Head", "--opt role.nose: unknown role 'nose'"),
    ("speed=3", "import kind 'tum' takes no option --opt speed; its options: --name, --body,"),
])
def test_import_options_are_checked(tmp_path, capsys, opt, words):
    tum = B.tum(tmp_path / "t.txt")
    body = B.bvh(tmp_path / "body.bvh")
    rc, err = _cli(capsys, "import", "tum", str(tum), "--body", str(body), "--opt", opt, "--out", str(tmp_path / "cap"))
    _one_error_line(rc, err, words)
    assert not (tmp_path / "cap").exists()


def test_import_option_checks_in_the_library(tmp_path):
    assert imp.check_options("ireplica", {"model.door": "d.ply", "model.chair": "c.ply"})["model"] == \
        {"door": "d.ply", "chair": "c.ply"}
    assert imp.check_options("aria", {"align_clocks": "false", "up": "Z"}) == {"align_clocks": False, "up": "z"}
    with pytest.raises(ConfigError, match="--model FILE gives one model to every object"):
        imp.check_options("ireplica", {"model": "a.ply", "model.door": "d.ply"})
    with pytest.raises(ConfigError, match="--opt motion: expected one of drag, hinge, free, static"):
        imp.check_options("ireplica", {"motion": "fly"})
    with pytest.raises(ConfigError, match=r"--opt camera_time_offset_s: expected a number from -1e\+10 to 1e\+10 s"):
        imp.check_options("tum", {"camera_time_offset_s": float("nan")})


def test_absurd_smpl_values_name_the_key_and_frame(tmp_path):
    poses = np.zeros((10, 72))
    poses[4, 5] = 1e300
    with pytest.raises(CaptureError, match=r"a\.npz: key 'poses': frame 4: holds an axis-angle component of 1e\+300 rad"):
        imp.read_amass(B.amass(tmp_path / "a.npz", n=10, poses=poses))
    trans = np.zeros((10, 3))
    trans[7, 2] = 1e30
    with pytest.raises(CaptureError, match=r"key 'trans': frame 7: holds a translation of 1e\+30 m"):
        imp.read_amass(B.amass(tmp_path / "a.npz", n=10, poses=np.zeros((10, 72)), trans=trans))
    with pytest.raises(CaptureError, match="key 'poses': must be a real numeric array, got a complex array"):
        imp.read_amass(B.amass(tmp_path / "a.npz", n=10, poses=np.zeros((10, 72), complex)))
    with zipfile.ZipFile(tmp_path / "raw.npz", "w") as z:  # a member stored as raw bytes
        z.writestr("poses", b"\0" * 64)
        z.writestr("trans.npy", B.npy(np.zeros((1, 3))))
    with pytest.raises(CaptureError, match=r"raw\.npz: key .poses.: member .poses. is stored as raw bytes, not as a \.npy array"):
        imp.read_amass(tmp_path / "raw.npz")
    tum = tmp_path / "far.txt"
    tum.write_text("0 0 0 0 0 0 0 1\n1 1e300 0 0 0 0 0 1\n")
    with pytest.raises(CaptureError, match=r"far\.txt: line 2: position \(1e\+300, 0, 0\) m is beyond"):
        imp.read_tum(tum)
    obj = tmp_path / "obj.json"
    obj.write_text(json.dumps({"locations": [{"time": 1e300, "position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}]}))
    with pytest.raises(CaptureError, match=r"key 'locations\[0\]\.time': time 1e\+300 s is beyond"):
        imp.read_ireplica_object(obj)


# ----------------------------------------------------------------------------- messages
def test_messages_speak_the_cli(tmp_path):
    tum = B.tum(tmp_path / "t.txt")
    with pytest.raises(CaptureError) as e:
        imp.import_capture("tum", [tum], tmp_path / "cap")
    assert "a TUM trajectory holds no body motion: give the IMU motion with --body FILE" in str(e.value)
    obj = tmp_path / "door.json"
    obj.write_text(json.dumps({"locations": [{"time": 0.1 * i, "position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}
                                             for i in range(3)]}))
    motion = tmp_path / "motion.json"
    motion.write_text(json.dumps([{"time": 0.05 * i, "pose": [0.0] * 72, "translation": [0, 0, 0]} for i in range(5)]))
    with pytest.raises(CaptureError) as e:
        imp.import_capture("ireplica", [obj, motion], tmp_path / "cap")
    assert "give --model FILE" in str(e.value) and "--opt model.door=FILE" in str(e.value)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps([{"time": np.float64(0.0).item(), "pose": "x" * 500, "translation": [0, 0, 0]}]))
    with pytest.raises(CaptureError) as e:
        imp.read_ireplica_motion(bad)
    msg = str(e.value)
    assert len(msg) < 200 and "np.float64" not in msg
    for m in (msg, "a TUM trajectory holds"):
        assert "pass " not in m and "=True" not in m


# ----------------------------------------------------------------------------- clocks
def test_aria_and_tum_clocks_are_aligned(tmp_path):
    mps = tmp_path / "mps"
    mps.mkdir()
    B.aria_csv(mps / "closed_loop_trajectory.csv", n=3000)  # 3 s from 149.2 s
    body = B.bvh(tmp_path / "body.bvh", n=60)                 # 3 s from 0 s
    rep = imp.import_capture("aria", [mps], tmp_path / "aria", body=body, scale=0.01)
    cap = read_capture(rep.path)
    assert cap.camera.t[0] == pytest.approx(cap.body.t[0])
    assert rep.camera_clock_shift_s == pytest.approx(-149.20261)
    assert "camera times shifted by -149.20261 s" in rep.streams["clocks"]
    assert cap.meta.extra["imported_from"]["camera_clock_shift_s"] == pytest.approx(-149.20261)
    assert not rep.warnings
    raw = imp.import_capture("aria", [mps], tmp_path / "raw", body=body, scale=0.01, align_clocks=False)
    assert read_capture(raw.path).camera.t[0] == pytest.approx(149.20261)
    assert "raw times kept" in raw.streams["clocks"] and any("do not overlap" in w for w in raw.warnings)
    # TUM: UNIX times, and a camera twice as long as the body: aligned, and a warning
    tum = B.tum(tmp_path / "t.txt", n=61)
    rep = imp.import_capture("tum", [tum], tmp_path / "tum", body=body, scale=0.01)
    cap = read_capture(rep.path)
    assert cap.camera.t[0] == 0.0 and rep.camera_clock_shift_s == pytest.approx(-1311868163.8697)
    assert any("differ" in w or "difference" in w for w in rep.warnings)
    # HPS: one clock, nothing shifted
    pk = B.hps_pickle(tmp_path / "m.pkl")
    cam = tmp_path / "cam.json"
    cam.write_text(json.dumps({str(i): {"position": [0, 0, 1.6], "quaternion": [1, 0, 0, 0]} for i in range(30)}))
    rep = imp.import_capture("hps", [pk, cam], tmp_path / "hps")
    assert rep.camera_clock_shift_s == 0.0 and "nothing shifted" in rep.streams["clocks"]


# ----------------------------------------------------------------------------- robustness
def _variants(data: bytes, rng: np.random.Generator, n: int) -> list[bytes]:
    out = [b"", rng.bytes(200), data[: len(data) // 2], data[:-7]]
    for _ in range(n):
        b = bytearray(data)
        for _ in range(int(rng.integers(1, 8))):
            b[int(rng.integers(len(b)))] = int(rng.integers(256))
        out.append(bytes(b))
    return out


def test_readers_raise_only_hops_errors(tmp_path):
    rng = np.random.default_rng(11)
    mps = tmp_path / "src"
    mps.mkdir()
    pts = mps / "global_points.csv.gz"
    with gzip.open(pts, "wt") as f:
        f.write("uid,graph_uid,px_world,py_world,pz_world,inv_dist_std,dist_std\n")
        for i in range(20):
            f.write(f"{i},g,{0.1 * i},0.5,1.0,0.01,0.01\n")
    ir_obj = mps / "obj.json"
    ir_obj.write_text(json.dumps({"center": [0, 0, 0], "hinge": [0.5, 0, 0], "locations": [
        {"time": 0.1 * i, "position": [0, 0, 0], "quaternion": [1, 0, 0, 0]} for i in range(3)]}))
    ir_mot = mps / "mot.json"
    ir_mot.write_text(json.dumps([{"time": 0.1 * i, "pose": [0.0] * 72, "translation": [0, 0, 0]} for i in range(3)]))
    cam = mps / "cam.json"
    cam.write_text(json.dumps({"0": {"position": [0, 0, 1], "quaternion": [1, 0, 0, 0]}, "1": None}))
    files = {
        "t.txt": (B.tum(mps / "t.txt", n=5), imp.read_tum),
        "closed_loop_trajectory.csv": (B.aria_csv(mps / "closed_loop_trajectory.csv", n=20), imp.read_aria_trajectory),
        "global_points.csv.gz": (pts, imp.read_aria_points),
        "m.pkl": (B.hps_pickle(mps / "m.pkl", n=3), imp.read_hps_motion),
        "cam.json": (cam, imp.read_hps_camera),
        "obj.json": (ir_obj, imp.read_ireplica_object),
        "mot.json": (ir_mot, imp.read_ireplica_motion),
        "a.npz": (B.amass(mps / "a.npz", n=3), imp.read_amass),
        "b.bvh": (B.bvh(mps / "b.bvh", n=3), read_bvh),
    }
    for name, (src, reader) in files.items():
        reader(src)  # the valid file reads
        data = src.read_bytes()
        for k, variant in enumerate(_variants(data, rng, 12)):
            p = tmp_path / f"v{k}_{name}"
            p.write_bytes(variant)
            try:
                reader(p)
            except HopsError as e:
                assert "\n" not in str(e) and p.name in str(e)
            except Exception as e:  # pragma: no cover - the failure to report
                pytest.fail(f"{reader.__name__} on variant {k} of {name}: {type(e).__name__}: {e}")
