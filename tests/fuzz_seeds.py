"""Reader fuzzing: valid seed inputs, hypothesis strategies that damage them, and a worker process
that runs one reader under a memory and a time limit.

Shared by the CI test (``tests/test_fuzz_readers.py``, fixed seed, few examples) and the longer
run (``tools/fuzz_readers.py``). Not a test module itself (no ``test_`` prefix).

- :data:`TARGETS`: one per reader (and one per file of a format-v1 capture): the seed files
  (``{relative path: bytes}``), the file to damage, its format kind, and the call.
- :func:`damaged` (a hypothesis strategy): the seed with that one file damaged: random bytes,
  a truncation, flipped bytes, a special file (folder, FIFO, ``/dev/zero``, symlink out of the
  folder, missing), or a structural change of its kind (JSON values replaced by other
  types/nesting, npz arrays with other shapes/dtypes/NaN/inf/huge values or raw members, CSV
  cells and columns, text tokens, BVH tokens and deep hierarchies, pickled values). Each example
  carries a one-line description of what was done.
- :class:`ReaderPool`: a worker subprocess (imports done once) that writes an example's files
  into a fresh folder, calls the reader with ``RLIMIT_AS`` set to its size after the imports
  plus a budget, checks the returned object, and answers with an :class:`Outcome`; the parent
  kills it after ``timeout_s`` and starts a new one.

Outcome statuses: ``ok`` (a valid object), ``hops`` (a HopsError, one line) are fine; ``invalid``
(an object that breaks the reader's contract), ``bad-message`` (a HopsError message of several
lines, longer than 1000 characters or with a raw repr such as ``np.float64(``), ``exception`` (any other exception),
``memory`` (MemoryError under the memory limit), ``timeout`` and ``crash`` (the worker died)
are findings; ``skipped`` means the damage could not be made on this file system.
"""
from __future__ import annotations

import gzip
import io
import json
import math
import os
import pickle
import select
import shutil
import struct
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

import builders as B

try:  # the worker process needs no hypothesis
    from hypothesis import strategies as st
except ImportError:  # pragma: no cover
    st = None

FINE = ("ok", "hops", "skipped")
#: Memory a reader may allocate beyond the worker's size after its imports, bytes.
DEFAULT_MEMORY_BUDGET = 1024**3
#: Per-example time limit of the CI test, s (readers take ~10-50 ms on the seeds).
DEFAULT_TIMEOUT_S = 5.0


# ============================================================================ file sets
@dataclass(frozen=True)
class Special:
    """A file that is not a regular file with content: ``kind`` is ``dir`` (an empty folder),
    ``fifo``, ``devzero`` (symlink to /dev/zero), ``symlink-out`` (symlink to a copy of the
    original content outside the input folder) or ``missing``."""

    kind: str
    data: bytes = b""


Files = dict  # relative path -> bytes | Special


def materialize(files: Files, root: Path) -> None:
    """Write a file set under ``root`` (which must exist); ``outside/`` holds symlink targets."""
    outside = root.parent / (root.name + ".outside")
    for rel, v in files.items():
        p = root / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(v, bytes):
            p.write_bytes(v)
        elif v.kind == "dir":
            p.mkdir(exist_ok=True)
        elif v.kind == "fifo":
            os.mkfifo(p)
        elif v.kind == "devzero":
            os.symlink("/dev/zero", p)
        elif v.kind == "symlink-out":
            outside.mkdir(exist_ok=True)
            q = outside / p.name
            q.write_bytes(v.data)
            os.symlink(q, p)
        elif v.kind == "missing":
            pass
        else:
            raise ValueError(v.kind)


def size_of(files: Files) -> int:
    return sum(len(v) if isinstance(v, bytes) else len(v.data) for v in files.values())


# ============================================================================ seeds
def _npz(**arrays) -> bytes:
    b = io.BytesIO()
    np.savez(b, **arrays)
    return b.getvalue()


def _capture_seed() -> Files:
    """The tiny capture of ``tests/conftest.py`` (with gt/ and its point clouds), as bytes."""
    from conftest import make_tiny_capture, make_tiny_gt_points
    from hops_graph.core.capture import write_capture

    with tempfile.TemporaryDirectory() as d:
        root = write_capture(make_tiny_capture(), Path(d) / "tiny", gt_points=make_tiny_gt_points())
        return {p.relative_to(root).as_posix(): p.read_bytes()
                for p in sorted(root.rglob("*")) if p.is_file()}


def _quat_wxyz(rng) -> list[float]:
    q = rng.normal(size=4)
    return (q / np.linalg.norm(q)).tolist()


def _hps_motion_seed() -> Files:
    rng = np.random.default_rng(0)
    d = {"poses": rng.normal(0, 0.3, (6, 72)), "transes": rng.normal(0, 0.5, (6, 3)).astype(np.float32),
         "gender": "male"}
    return {"motion.pkl": pickle.dumps(d, protocol=4)}


def _hps_camera_seed() -> Files:
    rng = np.random.default_rng(1)
    d = {str(i): {"position": rng.normal(size=3).tolist(), "quaternion": _quat_wxyz(rng)} for i in range(4)}
    d["2"] = None
    return {"camera.json": json.dumps(d).encode()}


def _ireplica_object_seed() -> Files:
    rng = np.random.default_rng(2)
    d = {"center": [1.0, 0.5, 0.8], "hinge": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
         "locations": [{"time": 0.1 * i, "position": rng.normal(size=3).tolist(),
                        "quaternion": _quat_wxyz(rng)} for i in range(4)]}
    return {"door.json": json.dumps(d).encode()}


def _ireplica_motion_seed() -> Files:
    rng = np.random.default_rng(3)
    d = [{"time": i / 30, "pose": rng.normal(0, 0.3, 72).round(4).tolist(),
          "shape": [0.0] * 10, "translation": rng.normal(0, 0.5, 3).round(4).tolist()} for i in range(4)]
    return {"motion.json": json.dumps(d).encode()}


ARIA_TRAJ_HEADER = ("graph_uid,tracking_timestamp_us,utc_timestamp_ns,tx_world_device,ty_world_device,"
                    "tz_world_device,qx_world_device,qy_world_device,qz_world_device,qw_world_device,"
                    "quality_score")


def _aria_trajectory_seed() -> Files:
    from scipy.spatial.transform import Rotation

    rows = [ARIA_TRAJ_HEADER]
    for i in range(8):
        q = Rotation.from_rotvec([0.0, 0.0, 0.01 * i]).as_quat()
        rows.append(f"g,{5_000_000 + i * 1000},0,{0.01 * i:.6f},0.5,1.6," + ",".join(f"{x:.9f}" for x in q) + ",0.9")
    return {"closed_loop_trajectory.csv": ("\n".join(rows) + "\n").encode()}


def _aria_points_seed() -> Files:
    rng = np.random.default_rng(5)
    lines = ["uid,graph_uid,px_world,py_world,pz_world,inv_dist_std,dist_std"]
    for i, p in enumerate(rng.uniform(-3, 3, (8, 3))):
        lines.append(f"{i},g,{p[0]:.6f},{p[1]:.6f},{p[2]:.6f},100,{0.01 * (i % 5):.3f}")
    return {"global_points.csv.gz": gzip.compress(("\n".join(lines) + "\n").encode(), mtime=0)}


def _tum_seed() -> Files:
    from scipy.spatial.transform import Rotation

    lines = ["# timestamp tx ty tz qx qy qz qw"]
    for i in range(6):
        q = Rotation.from_rotvec([0.0, 0.02 * i, 0.0]).as_quat()
        lines.append(f"{1305031102.0 + 0.033 * i:.4f} {0.1 * i:.4f} 0.2 1.5 " + " ".join(f"{x:.6f}" for x in q))
    return {"traj.txt": ("\n".join(lines) + "\n").encode()}


BVH_SEED = B.bvh_text(
    B.joint("Hips", "0.0 0.0 0.0",
            B.joint("Spine", "0.0 30.0 0.0",
                    B.joint("Head", "0.0 40.0 0.0", end="0.0 20.0 0.0"),
                    B.joint("LeftHand", "55.0 25.0 0.0"),
                    B.joint("RightHand", "-55.0 25.0 0.0")),
            channels=B.ROOT_ZXY),
    0.033333, ["0.0 92.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0",
               "1.0 92.0 0.0 5.0 0.0 0.0 0.0 0.0 0.0 2.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0",
               "2.0 92.0 0.0 10.0 0.0 0.0 0.0 0.0 0.0 4.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0",
               "3.0 92.0 0.0 15.0 0.0 0.0 0.0 0.0 0.0 6.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0 0.0"], indent="\t")


def _bvh_seed() -> Files:
    return {"clip.bvh": BVH_SEED.encode()}


def _amass_seed() -> Files:
    rng = np.random.default_rng(6)
    return {"clip_poses.npz": _npz(poses=rng.normal(0, 0.3, (5, 156)), trans=rng.normal(0, 0.5, (5, 3)),
                                   mocap_framerate=np.array(120.0), betas=np.zeros(16),
                                   gender=np.array("female"))}


def _config_seed() -> Files:
    from hops_graph.config import dump_toml
    from hops_graph.solvers import get_solver

    return {"config.toml": dump_toml(get_solver("graph").default_config()).encode()}


# ============================================================================ targets
@dataclass(frozen=True)
class Target:
    """A reader under fuzz: ``seed`` builds the valid file set, ``file`` is the one damaged,
    ``kind`` its format (picks the structural strategies), ``call`` the worker's call name and
    ``entry`` the path the reader is given (relative to the input folder; "" is the folder)."""

    name: str
    seed: Callable[[], Files]
    file: str
    kind: str
    call: str
    entry: str


_CAPTURE_FILES = {
    "meta.json": "json", "body.npz": "npz", "camera.npz": "npz", "contacts.json": "json",
    "calib.json": "json", "scene.ply": "ply", "objects/box/object.json": "json",
    "objects/box/model.ply": "ply", "objects/box/localizations.npz": "npz",
    "gt/body.npz": "npz", "gt/objects/box.npz": "npz", "gt/calib.json": "json",
    "gt/points/frame_0.npy": "npy",
}

TARGETS: dict[str, Target] = {}
for _f, _k in _CAPTURE_FILES.items():
    TARGETS[f"capture:{_f}"] = Target(f"capture:{_f}", _capture_seed, _f, _k, "capture", "")
TARGETS["capture:objects/box/"] = Target("capture:objects/box/", _capture_seed, "objects/box", "folder",
                                         "capture", "")
for _t in (
    Target("hps_motion", _hps_motion_seed, "motion.pkl", "pickle", "body_file", "motion.pkl"),
    Target("hps_camera", _hps_camera_seed, "camera.json", "json", "hps_camera", "camera.json"),
    Target("ireplica_object", _ireplica_object_seed, "door.json", "json", "ireplica_object", "door.json"),
    Target("ireplica_motion", _ireplica_motion_seed, "motion.json", "json", "body_file", "motion.json"),
    Target("aria_trajectory", _aria_trajectory_seed, "closed_loop_trajectory.csv", "csv",
           "aria_trajectory", "closed_loop_trajectory.csv"),
    Target("aria_points", _aria_points_seed, "global_points.csv.gz", "csvgz", "aria_points",
           "global_points.csv.gz"),
    Target("tum", _tum_seed, "traj.txt", "tum", "tum", "traj.txt"),
    Target("bvh", _bvh_seed, "clip.bvh", "bvh", "body_file", "clip.bvh"),
    Target("amass", _amass_seed, "clip_poses.npz", "npz", "body_file", "clip_poses.npz"),
    Target("config", _config_seed, "config.toml", "toml", "config", "config.toml"),
):
    TARGETS[_t.name] = _t


def _merge(*seeds: Callable[[], Files]) -> Callable[[], Files]:
    def build() -> Files:
        out: Files = {}
        for s in seeds:
            out.update(s())
        return out

    build.__name__ = "_".join(s.__name__ for s in seeds)
    return build


def _box_model_seed() -> Files:
    import trimesh

    b = io.BytesIO()
    trimesh.creation.box(extents=(0.8, 0.05, 2.0)).export(b, file_type="ply")
    return {"door_model.ply": b.getvalue()}


# End-to-end imports (import_capture writes and re-reads a capture): ``entry`` is the import
# kind, the sources and options are given by IMPORTS.
IMPORTS: dict[str, tuple[str, tuple[str, ...], dict[str, str]]] = {
    "import:tum": ("tum", ("traj.txt",), {"body": "clip.bvh"}),
    "import:aria": ("aria", (".",), {"body": "clip.bvh"}),
    "import:hps": ("hps", ("motion.pkl", "camera.json"), {}),
    "import:ireplica": ("ireplica", ("door.json", "motion.json"), {"model": "door_model.ply"}),
    "import:amass": ("amass", ("clip_poses.npz",), {}),
    "import:bvh": ("bvh", ("clip.bvh",), {}),
}
for _t in (
    Target("import:tum", _merge(_tum_seed, _bvh_seed), "traj.txt", "tum", "import", "import:tum"),
    Target("import:aria", _merge(_aria_trajectory_seed, _aria_points_seed, _bvh_seed),
           "closed_loop_trajectory.csv", "csv", "import", "import:aria"),
    Target("import:hps", _merge(_hps_motion_seed, _hps_camera_seed), "camera.json", "json", "import",
           "import:hps"),
    Target("import:ireplica", _merge(_ireplica_object_seed, _ireplica_motion_seed, _box_model_seed),
           "door.json", "json", "import", "import:ireplica"),
    Target("import:amass", _amass_seed, "clip_poses.npz", "npz", "import", "import:amass"),
    Target("import:bvh", _bvh_seed, "clip.bvh", "bvh", "import", "import:bvh"),
):
    TARGETS[_t.name] = _t

_SEED_CACHE: dict[Callable, Files] = {}


def seed_files(target: Target) -> Files:
    if target.seed not in _SEED_CACHE:
        _SEED_CACHE[target.seed] = target.seed()
    return dict(_SEED_CACHE[target.seed])


def cli_call(name: str) -> str | None:
    """The CLI variant of a target's call (``validate`` for capture files, ``import`` for the
    end-to-end imports), or None when the reader has no command of its own."""
    call = TARGETS[name].call
    return {"capture": "cli-validate", "import": "cli-import"}.get(call)


def select_targets(spec: str | None) -> list[str]:
    """Target names for a comma list of names or prefixes (``capture`` is every capture file)."""
    if not spec:
        return list(TARGETS)
    out = []
    for part in (s.strip() for s in spec.split(",") if s.strip()):
        hits = [n for n in TARGETS if n == part or n.startswith(part + ":") or n.startswith(part)]
        if not hits:
            raise SystemExit(f"unknown reader '{part}' (known: {', '.join(TARGETS)})")
        out.extend(h for h in hits if h not in out)
    return out


# ============================================================================ strategies
@dataclass
class Example:
    """One damaged input: the whole file set and a one-line description of the damage."""

    target: str
    files: Files
    how: str

    def __repr__(self) -> str:  # what hypothesis prints for a falsifying example
        return f"Example({self.target!r}, how={self.how!r}, {size_of(self.files)} bytes)"


if st is not None:
    HUGE_NUMBERS = [1e300, -1e300, 1e30, -1e30, 1e-320, 5e-324, 1e15, -1.0, 0.0, 2**63, -2**63 - 1,
                    10**400, float("nan"), float("inf"), float("-inf")]
    weird_text = st.one_of(
        st.text(max_size=12),
        st.sampled_from(["", "nan", "inf", "-inf", "1e400", "-1e400", "1e300", "1e-320", "0x10", "1_0",
                         "0", "-0", "-1", "1e30", "  7 ", "\x00", "\ufeff1", "٣", "True", "None", "1,2",
                         "a" * 250, "../../etc/passwd", "/", "é", "\udcff"[:0] + "\u2028"]),
    )
    json_scalars = st.one_of(
        st.none(), st.booleans(), st.integers(-2**70, 2**70), st.sampled_from(HUGE_NUMBERS),
        st.sampled_from([1.0, 1, True, "1", 0.5, -0.0, 2, 3, [], {}, [0, 0, 0], [1, 0, 0, 0]]),
        st.floats(allow_nan=True, allow_infinity=True), weird_text)
    json_values = st.recursive(json_scalars,
                               lambda kids: st.one_of(st.lists(kids, max_size=5),
                                                      st.dictionaries(weird_text, kids, max_size=4)),
                               max_leaves=12)
    DEPTHS = [2, 31, 33, 100, 1000, 5000, 200_000]

    def _paths(node, prefix=()):
        yield prefix
        if isinstance(node, dict):
            for k, v in node.items():
                yield from _paths(v, prefix + (k,))
        elif isinstance(node, list):
            for i, v in enumerate(node[:20]):
                yield from _paths(v, prefix + (i,))

    def _fmt_path(p) -> str:
        return "$" + "".join(f"[{k!r}]" if isinstance(k, str) else f"[{k}]" for k in p)

    _DEEP = "__FUZZ_DEEP_NESTING__"

    def _dumps(obj, deep: int | None = None) -> bytes:
        s = json.dumps(obj, allow_nan=True)
        if deep is not None:
            s = s.replace(json.dumps(_DEEP), "[" * deep + "]" * deep)
        return s.encode("utf-8", "surrogatepass")

    @st.composite
    def json_damage(draw, data: bytes):
        obj = json.loads(data)
        paths = list(_paths(obj))
        p = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(["replace", "replace", "replace", "delete", "deep", "huge", "grow",
                                   "wrap", "dup-key", "key"]))
        if op == "key" and not (p and isinstance(p[-1], str)):
            op = "replace"
        if op == "delete" and not p:
            op = "replace"
        import copy

        new = copy.deepcopy(obj)
        parent = new
        for k in p[:-1]:
            parent = parent[k]

        def put(v):
            nonlocal new
            if not p:
                new = v
            else:
                parent[p[-1]] = v

        old = parent[p[-1]] if p else new
        deep = None
        if op == "replace":
            v = draw(json_values)
            put(v)
            how = f"{_fmt_path(p)} = {json.dumps(v, allow_nan=True)[:60]}"
        elif op == "delete":
            del parent[p[-1]]
            how = f"del {_fmt_path(p)}"
        elif op == "deep":
            deep = draw(st.sampled_from(DEPTHS))
            put(_DEEP)
            how = f"{_fmt_path(p)} = {deep} nested lists"
        elif op == "huge":
            v = draw(st.sampled_from(HUGE_NUMBERS))
            if isinstance(old, list) and old and all(isinstance(x, (int, float)) for x in old):
                i = draw(st.integers(0, len(old) - 1))
                old = list(old)
                old[i] = v
                put(old)
                how = f"{_fmt_path(p)}[{i}] = {v!r}"
            else:
                put(v)
                how = f"{_fmt_path(p)} = {v!r}"
        elif op == "grow":
            n = draw(st.sampled_from([0, 2, 100, 5000]))
            v = old * n if isinstance(old, list) else [old] * n
            put(v)
            how = f"{_fmt_path(p)} repeated x{n}"
        elif op == "key":  # rename a key (HPS camera keys are frame indices)
            k = draw(st.one_of(weird_text, st.sampled_from(["-0", "\u0663", "1_0", " 7 ", "+3", "0x1", "99999999999999999999",
                                                            "1e3", "-1", "3.0", p[-1] + " ", p[-1].upper()])))
            parent[k] = parent.pop(p[-1])
            how = f"key {_fmt_path(p)} renamed {k!r}"
        elif op == "wrap":
            put([old])
            how = f"{_fmt_path(p)} wrapped in a list"
        else:  # a JSON text with a repeated key at the top (json keeps the last)
            text = _dumps(obj).decode("utf-8", "surrogatepass")
            if text.startswith("{") and len(text) > 2:
                v = draw(json_values)
                text = "{" + json.dumps("format" if "format" in text else "x") + ": " + \
                       json.dumps(v, allow_nan=True) + ", " + text[1:]
            return text.encode("utf-8", "surrogatepass"), "repeated key at the top level"
        return _dumps(new, deep), op + ": " + how

    # ---------------------------------------------------------------- npz / npy
    DTYPES = ["float32", "float16", "int8", "int64", "uint8", "bool", "complex128", "<U3", "S3",
              "object", "M8[s]", "V8", "<f8", ">f8"]
    SHAPES = [(), (0,), (1,), (2,), (7,), (3, 4, 4), (1, 1), (0, 3), (5, 0, 3), (2, 2, 2, 2)]
    _BOMBS: dict = {}  # decompression bombs are slow to build: one of each kind per run
    HUGE_HEADER_SHAPES = [(10**8, 72), (2**40,), (2**62,), (10**6, 24, 3), (-1,), (3, 10**12)]

    def _load_members(data: bytes) -> dict[str, np.ndarray]:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}

    def _as_dtype(a: np.ndarray, dt: str) -> np.ndarray:
        if dt == "object":
            return a.astype(object)
        if dt in ("<U3", "S3"):
            return a.astype(str).astype(dt) if a.dtype.kind not in "US" else a.astype(dt)
        if dt == "M8[s]":
            return np.zeros(a.shape, dtype="M8[s]")
        if dt == "V8":
            return np.zeros(a.shape, dtype="V8")
        if a.dtype.kind in "US":
            return np.zeros(a.shape, dtype=dt)
        with np.errstate(all="ignore"):
            return a.astype(dt)

    @st.composite
    def array_damage(draw, a: np.ndarray, name: str):
        """(array or raw npy bytes, description) for one array."""
        op = draw(st.sampled_from(["dtype", "shape", "shape", "reshape", "values", "values", "values",
                                   "header", "raw", "scalar"]))
        if op == "dtype":
            dt = draw(st.sampled_from(DTYPES))
            return _as_dtype(a, dt), f"{name}: dtype -> {dt}"
        if op == "shape":
            shp = draw(st.sampled_from(SHAPES))
            fill = np.resize(a.reshape(-1), int(np.prod(shp))) if a.size else np.zeros(int(np.prod(shp)), a.dtype)
            return fill.reshape(shp), f"{name}: shape {a.shape} -> {shp}"
        if op == "reshape":
            if a.ndim == 0:
                choices = [a.reshape(1), a.reshape(1, 1), np.stack([a, a])]
            else:
                choices = [a.reshape(-1), a[None], a.T, a[:0], a[:1], a[..., :1], np.concatenate([a, a])]
            i = draw(st.integers(0, len(choices) - 1))
            b = choices[i]
            return np.ascontiguousarray(b), f"{name}: shape {a.shape} -> {b.shape}"
        if op == "values":
            if a.dtype.kind not in "fiu" or a.size == 0:
                return np.full(max(a.size, 1), draw(st.sampled_from([np.nan, 1e300]))), f"{name}: -> float values"
            b = a.astype(np.float64).copy()
            v = draw(st.sampled_from([np.nan, np.inf, -np.inf, 1e300, -1e300, 1e30, 1e-320, 0.0, -1.0, 1e10,
                                      2.0**63, 1e5]))
            where = draw(st.sampled_from(["one", "all", "first"]))
            flat = b.reshape(-1)
            if where == "one":
                i = draw(st.integers(0, flat.size - 1))
                flat[i] = v
            elif where == "first":
                flat[0] = v
            else:
                flat[:] = v
            keep_int = a.dtype.kind in "iu" and math.isfinite(v) and abs(v) < 2**62
            return (b.astype(a.dtype) if keep_int else b), f"{name}: {where} value(s) = {v!r}"
        if op == "header":
            shp = draw(st.sampled_from(HUGE_HEADER_SHAPES))
            b = io.BytesIO()
            hdr = {"descr": "<f8", "fortran_order": False, "shape": shp}
            np.lib.format.write_array_header_1_0(b, hdr)
            b.write(b"\0" * 64)
            return b.getvalue(), f"{name}: npy header claims shape {shp}, 64 data bytes"
        if op == "raw":
            raw = draw(st.one_of(st.binary(max_size=64), st.just(b"")))
            return raw, f"{name}: member stored as {len(raw)} raw bytes (no npy header)"
        v = draw(st.sampled_from([np.float64(1.5), np.array(3), np.array("text"), np.array(np.nan)]))
        return np.asarray(v), f"{name}: -> 0-d {np.asarray(v).dtype}"

    def _npy_bytes(a: np.ndarray) -> bytes:
        b = io.BytesIO()
        np.lib.format.write_array(b, a, allow_pickle=True)
        return b.getvalue()

    def _zip(members: dict[str, bytes], compress: bool = False) -> bytes:
        b = io.BytesIO()
        with zipfile.ZipFile(b, "w", zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED) as z:
            for k, v in members.items():
                z.writestr(k, v)
        return b.getvalue()

    @st.composite
    def npz_damage(draw, data: bytes, heavy: bool = False):
        arrays = _load_members(data)
        keys = sorted(arrays)
        op = draw(st.sampled_from(["array"] * 6 + ["delete", "extra", "rename", "compressed", "bomb"]))
        members = {k + ".npy": _npy_bytes(v) for k, v in arrays.items()}
        if op == "array":
            k = draw(st.sampled_from(keys))
            v, how = draw(array_damage(arrays[k], k))
            members[k + ".npy"] = v if isinstance(v, bytes) else _npy_bytes(v)
            return _zip(members), how
        if op == "delete":
            k = draw(st.sampled_from(keys))
            del members[k + ".npy"]
            return _zip(members), f"{k}: deleted"
        if op == "extra":
            v = draw(st.sampled_from([np.zeros(3), np.array(["a"]), np.zeros((2, 2), dtype=object)]))
            members["extra.npy"] = _npy_bytes(v)
            return _zip(members), f"extra member of dtype {v.dtype}"
        if op == "rename":
            k = draw(st.sampled_from(keys))
            new = draw(st.sampled_from([k, k + ".txt", "../" + k + ".npy", k.upper() + ".npy", "/" + k + ".npy"]))
            members[new] = members.pop(k + ".npy")
            return _zip(members), f"member {k}.npy renamed {new}"
        if op == "compressed":
            return _zip(members, compress=True), "same arrays, deflate-compressed"
        # a compressed member of zeros that unpacks to much more than the archive
        k = draw(st.sampled_from(keys))
        n = draw(st.sampled_from([2**22, 2**25] if heavy else [2**20]))  # float64: 32 or 256 MiB; 8 MiB
        ck = (data, k, n)
        if ck in _BOMBS:
            return _BOMBS[ck]
        hdr = io.BytesIO()
        np.lib.format.write_array_header_1_0(hdr, {"descr": "<f8", "fortran_order": False, "shape": (n,)})
        zb = io.BytesIO()
        with zipfile.ZipFile(zb, "w", zipfile.ZIP_DEFLATED) as z:
            for kk, vv in members.items():
                if kk != k + ".npy":
                    z.writestr(kk, vv)
            with z.open(k + ".npy", "w", force_zip64=True) as m:
                m.write(hdr.getvalue())
                chunk = b"\0" * 2**20
                for _ in range(n * 8 // 2**20):
                    m.write(chunk)
        _BOMBS[ck] = zb.getvalue(), f"{k}: deflate bomb of {n * 8 / 2**20:g} MiB zeros, shape ({n},)"
        return _BOMBS[ck]

    @st.composite
    def npy_damage(draw, data: bytes):
        a = np.load(io.BytesIO(data), allow_pickle=False)
        v, how = draw(array_damage(a, "array"))
        return (v if isinstance(v, bytes) else _npy_bytes(v)), how

    # ---------------------------------------------------------------- text formats
    @st.composite
    def csv_damage(draw, data: bytes):
        import csv as _csv

        text = data.decode()
        rows = list(_csv.reader(io.StringIO(text)))
        op = draw(st.sampled_from(["cell"] * 5 + ["header", "drop-col", "extra-field", "short-row",
                                   "swap-rows", "dup-row", "latin1", "nul", "long-field", "only-header",
                                   "quote"]))
        r = draw(st.integers(1, len(rows) - 1))
        c = draw(st.integers(0, len(rows[0]) - 1))
        how = op
        if op == "cell":
            v = draw(weird_text)
            rows[r][c] = v
            how = f"row {r} column {rows[0][c]} = {v!r}"
        elif op == "header":
            v = draw(weird_text)
            how = f"header column {rows[0][c]} -> {v!r}"
            rows[0][c] = v
        elif op == "drop-col":
            how = f"column {rows[0][c]} dropped"
            rows = [row[:c] + row[c + 1:] for row in rows]
        elif op == "extra-field":
            rows[r].append("1")
            how = f"row {r} has an extra field"
        elif op == "short-row":
            rows[r] = rows[r][:c]
            how = f"row {r} cut to {c} fields"
        elif op == "swap-rows":
            r2 = draw(st.integers(1, len(rows) - 1))
            rows[r], rows[r2] = rows[r2], rows[r]
            how = f"rows {r} and {r2} swapped"
        elif op == "dup-row":
            rows.insert(r, list(rows[r]))
            how = f"row {r} repeated"
        elif op == "only-header":
            rows = rows[:1]
        out = io.StringIO()
        _csv.writer(out, lineterminator="\n").writerows(rows)
        b = out.getvalue().encode("utf-8", "surrogatepass")
        if op == "latin1":
            b = b.replace(b"g,", "é,".encode("latin-1"), 1)
            how = "a latin-1 byte in a row"
        elif op == "nul":
            b = b[: len(b) // 2] + b"\0" + b[len(b) // 2:]
            how = "a NUL byte in the middle"
        elif op == "long-field":
            b = b + b"1" * 200_000 + b"\n"
            how = "a 200000-character line at the end"
        elif op == "quote":
            b = b[: len(b) // 2] + b'"' + b[len(b) // 2:]
            how = "an unbalanced quote in the middle"
        return b, how

    @st.composite
    def csvgz_damage(draw, data: bytes, heavy: bool = False):
        raw = gzip.decompress(data)
        op = draw(st.sampled_from(["inner"] * 4 + ["garbage-inside", "concat"] + (["bomb"] if heavy else [])))
        if op == "inner":
            b, how = draw(csv_damage(raw))
            return gzip.compress(b, mtime=0), "gz of: " + how
        if op == "garbage-inside":
            g = draw(st.binary(min_size=1, max_size=256))
            return gzip.compress(g, mtime=0), f"gz of {len(g)} random bytes"
        if op == "concat":
            return data + draw(st.binary(max_size=16)), "bytes after the gzip member"
        n = draw(st.sampled_from([2**26 + 2**22, 2**28]))  # 68 MiB, 256 MiB of repeated rows
        if (data, n) in _BOMBS:
            return _BOMBS[data, n]
        line = raw.splitlines(keepends=True)[1]
        comp = __import__("zlib").compressobj(9, 8, 31)
        parts = [comp.compress(raw)]
        blk = line * (2**20 // len(line))
        for _ in range(n // len(blk)):
            parts.append(comp.compress(blk))
        parts.append(comp.flush())
        _BOMBS[data, n] = b"".join(parts), f"gz bomb: {n / 2**20:g} MiB of repeated rows"
        return _BOMBS[data, n]

    @st.composite
    def token_damage(draw, data: bytes, specials: list[str]):
        """Lines of whitespace-separated tokens: replace/delete/add a token, move lines."""
        lines = data.decode().split("\n")
        nonempty = [i for i, ln in enumerate(lines) if ln.strip()]
        i = draw(st.sampled_from(nonempty))
        toks = lines[i].split()
        op = draw(st.sampled_from(["token"] * 5 + ["del-token", "add-token", "del-line", "dup-line",
                                   "swap-lines", "latin1", "crlf", "one-line"]))
        if op == "token":
            j = draw(st.integers(0, len(toks) - 1))
            v = draw(st.one_of(weird_text, st.sampled_from(specials)))
            toks[j] = v
            lines[i] = " ".join(toks)
            how = f"line {i + 1} token {j} = {v!r}"
        elif op == "del-token":
            j = draw(st.integers(0, len(toks) - 1))
            del toks[j]
            lines[i] = " ".join(toks)
            how = f"line {i + 1} token {j} deleted"
        elif op == "add-token":
            v = draw(st.one_of(weird_text, st.sampled_from(specials)))
            lines[i] = lines[i] + " " + v
            how = f"line {i + 1} gets token {v!r}"
        elif op == "del-line":
            del lines[i]
            how = f"line {i + 1} deleted"
        elif op == "dup-line":
            n = draw(st.sampled_from([1, 2, 50]))
            lines[i:i] = [lines[i]] * n
            how = f"line {i + 1} repeated {n} more times"
        elif op == "swap-lines":
            k = draw(st.sampled_from(nonempty))
            lines[i], lines[k] = lines[k], lines[i]
            how = f"lines {i + 1} and {k + 1} swapped"
        elif op == "one-line":
            lines = [lines[i]]
            how = f"only line {i + 1} kept"
        b = "\n".join(lines).encode("utf-8", "surrogatepass")
        if op == "latin1":
            b = b.replace(b" ", b"\xe9", 1)
            how = "a latin-1 byte"
        elif op == "crlf":
            b = b.replace(b"\n", b"\r\n")
            how = "CRLF line ends"
        return b, how

    TUM_SPECIALS = ["1e300", "nan", "inf", "1e-320", "0", "-1", "#", "1,2", "1305031102.0", "2", "0.5"]
    BVH_SPECIALS = ["{", "}", "JOINT", "ROOT", "End", "Site", "CHANNELS", "OFFSET", "MOTION", "Frames:",
                    "Frame", "Time:", "HIERARCHY", "0", "-1", "3", "6", "7", "1000000000", "1e18", "nan",
                    "inf", "1e300", "-0.05", "1e-320", "Xrotation", "Xposition", "Wrotation"]

    @st.composite
    def bvh_damage(draw, data: bytes):
        op = draw(st.sampled_from(["token"] * 4 + ["deep", "wide", "frames", "frame-time"]))
        text = data.decode()
        if op == "token":
            return draw(token_damage(data, BVH_SPECIALS))
        if op == "frames":
            v = draw(st.sampled_from(["0", "-1", "1000000000", "10000000000000000000", "abc", "4.5", "", "5"]))
            return text.replace("Frames: 4", f"Frames: {v}").encode(), f"Frames: {v}"
        if op == "frame-time":
            v = draw(st.sampled_from(["0", "-0.05", "nan", "inf", "1e-300", "1e300", "1e-320", "abc", "0.0000001"]))
            return text.replace("Frame Time: 0.033333", f"Frame Time: {v}").encode(), f"Frame Time: {v}"
        depth = draw(st.sampled_from([50, 129, 1001, 5000]))
        head = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0",
                "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
        if op == "deep":
            body = []
            for k in range(depth):
                body += [f"JOINT J{k}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
            body += ["}"] * depth
            n_ch = 6 + 3 * depth
            how = f"{depth} nested joints"
        else:
            body = []
            for k in range(depth):
                body += [f"JOINT J{k}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation", "}"]
            n_ch = 6 + 3 * depth
            how = f"{depth} sibling joints"
        frames = ["MOTION", "Frames: 2", "Frame Time: 0.033333"] + [" ".join(["0"] * n_ch)] * 2
        return "\n".join(head + body + ["}"] + frames).encode() + b"\n", how

    @st.composite
    def toml_damage(draw, data: bytes):
        op = draw(st.sampled_from(["token"] * 3 + ["deep", "value", "binary"]))
        if op == "token":
            return draw(token_damage(data, ["=", "[", "]", "[[x]]", '"', "nan", "inf", "1e400", "-1",
                                            "true", "{}", "[]"]))
        if op == "binary":
            b = draw(st.binary(min_size=1, max_size=256))
            return b"\xff\xfe" + b, "binary bytes"
        lines = data.decode().split("\n")
        keyed = [i for i, ln in enumerate(lines) if "=" in ln]
        i = draw(st.sampled_from(keyed))
        key = lines[i].split("=")[0]
        if op == "deep":
            d = draw(st.sampled_from(DEPTHS))
            lines[i] = key + "= " + "[" * d + "]" * d
            how = f"{key.strip()} = {d} nested arrays"
        else:
            v = draw(st.sampled_from(['"abc"', "-1", "0", "1e400", "nan", "inf", "-inf", "1e300", "[1, 2]",
                                      "{a = 1}", "true", "1979-05-27", "99999999999999999999", '""',
                                      '"' + "a" * 300 + '"']))
            lines[i] = key + "= " + v
            how = f"{key.strip()} = {v}"
        return "\n".join(lines).encode(), how

    # ---------------------------------------------------------------- PLY
    @st.composite
    def ply_damage(draw, data: bytes):
        end = data.index(b"end_header\n") + len(b"end_header\n")
        header = data[:end].decode("ascii").split("\n")
        body = data[end:]
        op = draw(st.sampled_from(["count", "count", "type", "format", "body-nan", "body-cut", "line"]))
        if op == "count":
            i = next(k for k, ln in enumerate(header) if ln.startswith("element vertex"))
            v = draw(st.sampled_from(["0", "-1", "1000000000", "4294967296", "1e3", "abc", "99999999999999999999"]))
            header[i] = f"element vertex {v}"
            how = f"header: element vertex {v}"
        elif op == "type":
            i = next(k for k, ln in enumerate(header) if ln.startswith("property double"))
            v = draw(st.sampled_from(["float", "uchar", "int64", "list uchar int", "bogus", "double double"]))
            header[i] = header[i].replace("double", v, 1)
            how = f"header: {header[i]}"
        elif op == "format":
            v = draw(st.sampled_from(["ascii 1.0", "binary_big_endian 1.0", "binary_little_endian 2.0", "xyz"]))
            header[1] = f"format {v}"
            how = f"header: format {v}"
        elif op == "body-nan":
            v = np.frombuffer(body[: (len(body) // 8) * 8], dtype="<f8").copy() if len(body) >= 8 else np.zeros(0)
            if len(v):
                v[draw(st.integers(0, len(v) - 1))] = draw(st.sampled_from([np.nan, np.inf, 1e300, 1e30]))
            body = v.tobytes() + body[len(v) * 8:]
            how = "a vertex value set to NaN/inf/huge"
        elif op == "body-cut":
            body = body[: draw(st.integers(0, max(len(body) - 1, 0)))]
            how = f"data cut to {len(body)} bytes"
        else:
            i = draw(st.integers(1, len(header) - 2))
            v = draw(weird_text)
            header[i] = v
            how = f"header line {i + 1} = {v!r}"
        return "\n".join(header).encode("utf-8", "surrogatepass") + body, how

    # ---------------------------------------------------------------- pickle
    def _nested(depth: int, width: int):
        x = [0.0]
        for _ in range(depth):
            x = [x] * width
        return x

    class _NotAllowed:  # pickled by reference: the restricted loader must refuse it
        pass

    @st.composite
    def pickle_damage(draw, data: bytes):
        d = pickle.loads(data)
        keys = sorted(d)
        op = draw(st.sampled_from(["value"] * 5 + ["delete", "top", "protocol", "global"]))
        proto = 4
        if op == "value":
            k = draw(st.sampled_from(keys))
            a = np.asarray(d[k]) if k != "gender" else np.zeros((6, 3))
            kind = draw(st.sampled_from(["array", "array", "list", "nested", "scalar", "json"]))
            if kind == "array":
                v, how = draw(array_damage(a, k))
                if isinstance(v, bytes):
                    v, how = v, f"{k}: {len(v)} bytes instead of an array"
            elif kind == "list":
                v, how = a.tolist(), f"{k}: as nested python lists"
                if draw(st.booleans()) and v:
                    v[0] = draw(json_scalars)
                    how += f", first row {v[0]!r}"
            elif kind == "nested":
                dep, w = draw(st.sampled_from([(25, 10), (40, 2), (3, 1000), (1000, 1)]))
                v, how = _nested(dep, w), f"{k}: a list nested {dep} deep and {w} wide (shared)"
            elif kind == "scalar":
                v = draw(st.sampled_from([None, 0, 1.5, "abc", b"\x00\x01", 10**400, complex(1, 2), True]))
                how = f"{k}: {v!r}"[:80]
            else:
                v = draw(json_values)
                how = f"{k}: {v!r}"[:80]
            d[k] = v
        elif op == "delete":
            k = draw(st.sampled_from(keys))
            del d[k]
            how = f"{k}: deleted"
        elif op == "top":
            d = draw(st.sampled_from([[1, 2], (d,), np.zeros(3), "poses", None, {1: 2}, [d]]))
            how = f"top level is a {type(d).__name__}"
        elif op == "protocol":
            proto = draw(st.sampled_from([0, 1, 2, 5]))
            how = f"protocol {proto}"
        else:
            d["extra"] = draw(st.sampled_from([len, _NotAllowed, np.random.default_rng, Path("x")]))
            how = f"extra value pickled by reference: {d['extra']!r}"[:80]
        try:
            return pickle.dumps(d, protocol=proto), how
        except Exception as e:  # not picklable (e.g. a local class): keep the seed
            return data, f"{how} (not picklable: {type(e).__name__}; seed kept)"

    STRUCTURAL = {"json": lambda d, h: json_damage(d), "npz": npz_damage,
                  "npy": lambda d, h: npy_damage(d), "csv": lambda d, h: csv_damage(d),
                  "csvgz": csvgz_damage, "tum": lambda d, h: token_damage(d, TUM_SPECIALS),
                  "bvh": lambda d, h: bvh_damage(d), "toml": lambda d, h: toml_damage(d),
                  "ply": lambda d, h: ply_damage(d), "pickle": lambda d, h: pickle_damage(d)}

    @st.composite
    def byte_damage(draw, data: bytes):
        op = draw(st.sampled_from(["random", "truncate", "truncate", "flip", "special"]))
        if op == "random":
            b = draw(st.binary(max_size=600))
            return b, f"{len(b)} random bytes"
        if op == "truncate":
            n = draw(st.integers(0, max(len(data) - 1, 0)))
            return data[:n], f"truncated to {n} of {len(data)} bytes"
        if op == "flip":
            b = bytearray(data)
            edits = draw(st.lists(st.tuples(st.integers(0, max(len(b) - 1, 0)), st.integers(0, 255)),
                                  min_size=1, max_size=6))
            for i, v in edits:
                if b:
                    b[i] = v
            return bytes(b), f"bytes replaced at {sorted(i for i, _ in edits)}"
        kind = draw(st.sampled_from(["dir", "fifo", "devzero", "symlink-out", "missing"]))
        return Special(kind, data if kind == "symlink-out" else b""), f"the file is a {kind}"

    OBJECT_NAMES = ["a" * 250, "a" * 101, "a" * 100, "x y", "\u00e9" * 60, ".hidden", "-rf", "con", "a\\b",
                    "box\nx", "..", "~", "$HOME", "\u202ebox", " box", "box ", "CAPS"]

    @st.composite
    def folder_damage(draw, files: Files, folder: str):
        """Rename an object's folder (and every reference to it) or replace it by a file."""
        op = draw(st.sampled_from(["rename"] * 4 + ["file", "empty"]))
        old = folder.rsplit("/", 1)[-1]
        inside = {k: v for k, v in files.items() if k.startswith(folder + "/")}
        out = {k: v for k, v in files.items() if k not in inside}
        if op == "file":
            out[folder] = b"not a folder"
            return out, "the object folder is a file"
        if op == "empty":
            out[folder] = Special("dir")
            return out, "the object folder is empty"
        new = draw(st.one_of(st.sampled_from(OBJECT_NAMES), st.text(min_size=1, max_size=20).filter(
            lambda x: "/" not in x and "\x00" not in x and x not in (".", ".."))))
        parent = folder.rsplit("/", 1)[0]
        for k, v in inside.items():
            out[parent + "/" + new + k[len(folder):]] = v
        if "contacts.json" in out:
            c = json.loads(out["contacts.json"])
            for it in c.get("intervals", []):
                if it.get("object") == old:
                    it["object"] = new
            out["contacts.json"] = json.dumps(c).encode("utf-8", "surrogatepass")
        g = f"gt/objects/{old}.npz"
        if g in out:
            out[f"gt/objects/{new}.npz"] = out.pop(g)
        return out, f"object folder renamed {new!r}"[:120]

    def _reparses(kind: str, b) -> bool:
        """Whether a damaged file can take a second structural damage of its kind."""
        if not isinstance(b, bytes) or len(b) > 200_000:  # not on bombs: slow to unpack here
            return False
        try:
            if kind == "json":
                if b.count(b"[") + b.count(b"{") > 500:  # deep nesting: parse depth depends on the stack
                    return False
                json.loads(b)
            elif kind == "npz":
                return all(isinstance(v, np.ndarray) for v in _load_members(b).values())
            elif kind == "npy":
                return isinstance(np.load(io.BytesIO(b), allow_pickle=False), np.ndarray)
            elif kind == "csvgz":
                import csv as _csv

                rows = list(_csv.reader(io.StringIO(gzip.decompress(b).decode())))
                return len(rows) >= 2 and all(rows)
            elif kind == "csv":
                import csv as _csv

                rows = list(_csv.reader(io.StringIO(b.decode())))
                return len(rows) >= 2 and all(rows)
            elif kind in ("tum", "bvh", "toml"):
                t = b.decode()
                return any(ln.strip() for ln in t.split("\n")) and (kind != "toml" or "=" in t) and \
                    (kind != "bvh" or "Frames: 4" in t)
            elif kind == "ply":
                lines = b[:b.index(b"end_header\n")].decode("ascii").split("\n")
                return len(lines) >= 3 and lines[1].startswith("format") and \
                    any(ln.startswith("element vertex") for ln in lines) and \
                    any(ln.startswith("property double") for ln in lines)
            elif kind == "pickle":
                d = pickle.loads(b)
                return isinstance(d, dict) and bool(d) and all(isinstance(v, (np.ndarray, str)) for v in d.values())
            return True
        except Exception:
            return False

    @st.composite
    def twice(draw, kind: str, data: bytes, heavy: bool):
        """Two structural damages of the same file, the second on the result of the first."""
        b, how = draw(STRUCTURAL[kind](data, heavy))
        if _reparses(kind, b):
            b2, how2 = draw(STRUCTURAL[kind](b, heavy))
            return b2, f"{how}; then {how2}"
        return b, how

    def damaged(name: str, structural_weight: int = 3, heavy: bool = False):
        """Strategy of :class:`Example` for target ``name``: the seed with its file damaged.
        ``heavy`` adds decompression bombs of 128-256 MiB (slow; the tool's ``--heavy``)."""
        t = TARGETS[name]
        files = seed_files(t)
        if t.kind == "folder":
            return folder_damage(files, t.file).map(lambda r: Example(name, r[0], f"{t.file}: {r[1]}"))
        data = files[t.file]
        structural = STRUCTURAL[t.kind](data, heavy)
        strat = st.one_of(*([structural] * structural_weight), byte_damage(data), twice(t.kind, data, heavy))

        def build(res):
            v, how = res
            out = dict(files)
            out[t.file] = v
            return Example(name, out, f"{t.file}: {how}")

        return strat.map(build)


# ============================================================================ outcomes
@dataclass
class Outcome:
    status: str
    exc_type: str = ""
    message: str = ""
    last_frame: str = ""
    traceback: str = ""
    seconds: float = 0.0
    detail: str = ""

    @property
    def fine(self) -> bool:
        return self.status in FINE

    def signature(self, target: str) -> tuple:
        return (target.split(":")[0] if self.status in ("hops",) else target, self.status,
                self.exc_type, self.last_frame)

    def describe(self) -> str:
        s = f"{self.status}: {self.exc_type}: {self.message}".strip()
        if self.last_frame:
            s += f"\n  raised at {self.last_frame}"
        if self.detail:
            s += f"\n  {self.detail}"
        if self.traceback:
            s += "\n" + "\n".join("  | " + ln for ln in self.traceback.rstrip().splitlines()[-12:])
        return s


# ============================================================================ checks (worker side)
def _finite(a) -> bool:
    return isinstance(a, np.ndarray) and a.dtype.kind == "f" and bool(np.isfinite(a).all())


def _check_times(t, what) -> list[str]:
    p = []
    if not isinstance(t, np.ndarray) or t.ndim != 1 or t.dtype.kind != "f":
        return [f"{what}: times are not a float (N,) array"]
    if not np.isfinite(t).all():
        p.append(f"{what}: times not finite")
    elif len(t) > 1 and not (np.diff(t) > 0).all():
        p.append(f"{what}: times not strictly increasing")
    return p


def _check_body(b) -> list[str]:
    from hops_graph.core.capture import BodyStream

    if not isinstance(b, BodyStream):
        return [f"body is a {type(b).__name__}"]
    p = _check_times(b.t, "body")
    n, j = len(b.t), len(b.joint_names)
    if n == 0:
        p.append("body has no frame")
    if getattr(b.local_rotvec, "shape", None) != (n, j, 3) or not _finite(b.local_rotvec):
        p.append(f"body local_rotvec shape {getattr(b.local_rotvec, 'shape', None)} or not finite")
    if getattr(b.root_translation, "shape", None) != (n, 3) or not _finite(b.root_translation):
        p.append("body root_translation has the wrong shape or is not finite")
    if getattr(b.offsets, "shape", None) != (j, 3) or not _finite(b.offsets):
        p.append("body offsets have the wrong shape or are not finite")
    return p


def _check_poses(t, T, what, nan_rows: bool) -> list[str]:
    p = _check_times(t, what)
    if not isinstance(T, np.ndarray) or T.shape != (len(t), 4, 4):
        return p + [f"{what}: poses shape {getattr(T, 'shape', None)} for {len(t)} times"]
    full = np.isfinite(T).all(axis=(1, 2))
    if nan_rows:
        if (~full & ~np.isnan(T).all(axis=(1, 2))).any():
            p.append(f"{what}: a pose is partly NaN or infinite")
    elif not full.all():
        p.append(f"{what}: a pose is not finite")
    return p


def _range_problems(cap) -> list[str]:
    """Values outside the physical ranges of hops_graph.limits that the reader let through."""
    from hops_graph import limits as L

    p = []

    def pos(a, what):
        a = np.asarray(a, np.float64)
        a = a[np.isfinite(a)]
        if a.size and np.abs(a).max() > L.MAX_POSITION_M:
            p.append(f"{what}: a position of {np.abs(a).max():g} m (limit {L.MAX_POSITION_M:g} m)")

    def times(t, what):
        t = np.asarray(t, np.float64)
        if t.size and np.abs(t).max() > L.MAX_ABS_TIME_S:
            p.append(f"{what}: a time of {np.abs(t).max():g} s (limit {L.MAX_ABS_TIME_S:g} s)")
        if t.size > 1:
            d = np.diff(t)
            if d.min() < L.MIN_TIME_STEP_S:
                p.append(f"{what}: a time step of {d.min():g} s (limit {L.MIN_TIME_STEP_S:g} s)")
            med = float(np.median(d))
            if not (1 / L.MAX_RATE_HZ <= med <= 1 / L.MIN_RATE_HZ):
                p.append(f"{what}: median rate {1 / med:g} Hz outside {L.MIN_RATE_HZ:g}..{L.MAX_RATE_HZ:g} Hz")

    def body(b, what):
        pos(b.root_translation, f"{what} root_translation")
        pos(b.offsets, f"{what} offsets")
        times(b.t, what)

    body(cap.body, "body.npz")
    if len(cap.camera.t):
        pos(cap.camera.T_world_camera[:, :3, 3], "camera.npz T_world_camera")
        times(cap.camera.t, "camera.npz")
    for name, o in cap.objects.items():
        pos(o.localizations.T_world_object[:, :3, 3], f"objects/{name} T_world_object")
        pos(o.model.vertices, f"objects/{name} model")
        t = o.localizations.t
        if t.size and np.abs(t).max() > L.MAX_ABS_TIME_S:
            p.append(f"objects/{name}/localizations.npz: a time of {np.abs(t).max():g} s")
        if len(name) > L.MAX_NAME_CHARS:
            p.append(f"object name of {len(name)} characters")
    if cap.scene_points is not None:
        pos(cap.scene_points, "scene.ply")
    if not isinstance(cap.meta.name, str) or len(cap.meta.name) > 10 * L.MAX_NAME_CHARS:
        p.append(f"meta name {str(cap.meta.name)[:40]!r}")
    c = cap.calib
    if c.camera_time_offset is not None and abs(c.camera_time_offset) > L.MAX_ABS_TIME_S:
        p.append(f"calib camera_time_offset {c.camera_time_offset:g} s")
    for T, what in ((c.T_head_camera, "calib T_head_camera"), (c.T_world_imu, "calib T_world_imu")):
        if T is not None:
            pos(np.asarray(T)[:3, 3], what)
    if cap.gt is not None:
        body(cap.gt.body, "gt/body.npz")
        for name, (_, T) in cap.gt.objects.items():
            pos(T[:, :3, 3], f"gt/objects/{name}.npz")
    return p


def _check_capture(cap) -> list[str]:
    from hops_graph.core.capture import Capture

    if not isinstance(cap, Capture):
        return [f"read_capture returned a {type(cap).__name__}"]
    p = _check_body(cap.body)
    if len(cap.camera.t):
        p += _check_poses(cap.camera.t, cap.camera.T_world_camera, "camera", nan_rows=True)
        c = cap.camera.confidence
        if not _finite(c) or (c < 0).any() or (c > 1).any():
            p.append("camera confidence not finite in [0, 1]")
    for name, o in cap.objects.items():
        p += _check_poses(o.localizations.t, o.localizations.T_world_object, f"objects/{name}", nan_rows=True)
        v = o.model.vertices
        if not _finite(v) or v.ndim != 2 or v.shape[1] != 3 or not len(v):
            p.append(f"objects/{name} model vertices not a finite (V,3) array")
        f = o.model.faces
        if f is not None and (f.ndim != 2 or f.shape[1] != 3 or (len(f) and (f.min() < 0 or f.max() >= len(v)))):
            p.append(f"objects/{name} model faces index outside the vertices")
    if cap.scene_points is not None and (not _finite(cap.scene_points) or cap.scene_points.ndim != 2 or cap.scene_points.shape[1] != 3):
        p.append("scene not a finite (P,3) array")
    for ci in cap.contacts:
        if not (math.isfinite(ci.start) and math.isfinite(ci.end) and ci.start < ci.end):
            p.append("contact interval not finite and ordered")
    if not isinstance(cap.meta.name, str):
        p.append(f"meta name is a {type(cap.meta.name).__name__}")
    if cap.gt is not None:
        p += _check_body(cap.gt.body)
    return p + _range_problems(cap)


def check_result(call: str, r: Any) -> list[str]:
    """Problems of a reader's returned object (empty when it keeps the reader's contract)."""
    if call == "capture":
        return _check_capture(r)
    if call == "body_file":
        if not (isinstance(r, tuple) and len(r) == 3):
            return [f"read_body_file returned {type(r).__name__}"]
        return _check_body(r[0])
    if call == "hps_camera":
        t, T, c = r
        p = _check_poses(t, T, "camera", nan_rows=True)
        if not isinstance(c, np.ndarray) or c.shape != t.shape:
            p.append("confidence shape")
        return p
    if call == "ireplica_object":
        p = _check_poses(r.t, r.T, "object", nan_rows=False)
        if len(r.t) == 0:
            p.append("no location")
        for v, what in ((r.center, "center"), (r.hinge_point, "hinge point"), (r.hinge_axis, "hinge axis")):
            if v is not None and (not _finite(v) or v.shape != (3,)):
                p.append(f"{what} not 3 finite numbers")
        return p
    if call in ("aria_trajectory", "tum"):
        t, T = r
        p = _check_poses(t, T, call, nan_rows=False)
        return p + ([] if len(t) else ["no pose"])
    if call == "aria_points":
        if not _finite(r) or r.ndim != 2 or r.shape[1] != 3 or not len(r):
            return ["points not a non-empty finite (P,3) array"]
        return []
    if call == "import":
        from hops_graph.core.capture import read_capture

        return _check_capture(read_capture(r.path))
    if call in ("cli-validate", "cli-import"):
        p = []
        if r.rc not in (0, 2):
            p.append(f"exit code {r.rc}: {r.stderr.strip()[:300]}")
        if "Traceback" in r.stderr:
            p.append("a traceback on stderr")
        if r.rc == 2:
            why = message_problem(r.stderr)
            if why:
                p.append(f"stderr: {why}: {r.stderr.strip()[:300]!r}")
        return p
    if call in ("config", "selftest-alloc"):
        return []
    return [f"unknown call {call}"]


@dataclass
class CliResult:
    rc: int
    stderr: str


def _cli(argv: list[str]) -> CliResult:
    """``hops_graph.cli.main(argv)``; an internal error (exit 3) is re-raised with its traceback."""
    from contextlib import redirect_stderr, redirect_stdout

    from hops_graph import cli

    err = io.StringIO()
    with redirect_stdout(io.StringIO()), redirect_stderr(err):
        rc = cli.main(argv)
    if rc == 3:  # run the command again without the CLI's safety net, to get the traceback
        args = cli.build_parser().parse_args(argv)
        with redirect_stdout(io.StringIO()), redirect_stderr(io.StringIO()):
            args.func(args)
    return CliResult(int(rc), err.getvalue())


#: CLI flags of the import options used by IMPORTS.
_CLI_FLAGS = {"body": "--body", "model": "--model"}


def _call(call: str, root: Path, entry: str):
    if call == "cli-validate":
        return _cli(["validate", str(root)])
    if call == "cli-import":
        kind, sources, options = IMPORTS[entry]
        argv = ["import", kind, *[str(root / s) for s in sources], "--out", str(root.parent / "imported")]
        for k, v in options.items():
            argv += [_CLI_FLAGS[k], str(root / v)]
        return _cli(argv)
    if call == "capture":
        from hops_graph.core.capture import read_capture

        return read_capture(root)
    from hops_graph.io import importers as imp

    if call == "import":
        kind, sources, options = IMPORTS[entry]
        return imp.import_capture(kind, [root / s for s in sources], root.parent / "imported",
                                  **{k: root / v for k, v in options.items()})

    p = root / entry
    if call == "body_file":
        return imp.read_body_file(p)
    if call == "hps_camera":
        return imp.read_hps_camera(p)
    if call == "ireplica_object":
        return imp.read_ireplica_object(p)
    if call == "aria_trajectory":
        return imp.read_aria_trajectory(p)
    if call == "aria_points":
        return imp.read_aria_points(p, max_dist_std_m=0.035)
    if call == "tum":
        return imp.read_tum(p)
    if call == "selftest-alloc":  # the memory limit works: 4 GiB must fail
        return np.ones(2**29)
    if call == "config":
        from hops_graph.pipeline import resolve_solver_config

        return resolve_solver_config("graph", p)
    raise ValueError(call)


#: Longest acceptable HopsError message (one line on a terminal; input paths are short here).
MAX_MESSAGE_CHARS = 1000
RAW_REPRS = ("np.float64(", "np.int64(", "np.float32(", "np.str_(", "np.True_", "np.False_", "array(")


def message_problem(text: str, shown: str | None = None) -> str | None:
    """Why a one-line error message is not one clean line (None if it is): several lines, raw
    control characters (a file name's escape sequences reach the terminal), a raw repr, too long."""
    body = text.strip()
    if "\n" in body or "\r" in body:
        return "several lines"
    ctrl = sorted({c for c in body if ord(c) < 32 or 127 <= ord(c) < 160})
    if ctrl:
        return "raw control character(s) " + ", ".join(f"U+{ord(c):04X}" for c in ctrl[:3])
    bad = [r for r in RAW_REPRS if r in body]
    if bad:
        return f"raw repr {bad[0]}"
    if len(shown if shown is not None else body) > MAX_MESSAGE_CHARS:
        return f"{len(shown if shown is not None else body)} characters long"
    return None


def run_one(call: str, files: Files, entry: str, workdir: Path) -> Outcome:
    """Materialize ``files`` in a fresh folder under ``workdir`` and run the reader (worker side)."""
    import traceback

    from hops_graph.errors import HopsError

    root = Path(tempfile.mkdtemp(dir=workdir)) / "in"
    root.mkdir()
    t0 = time.perf_counter()
    try:
        try:
            materialize(files, root)
        except OSError as e:  # the damage cannot be made on this file system (a name too long)
            return Outcome("skipped", type(e).__name__, str(e))
        t0 = time.perf_counter()
        r = _call(call, root, entry)
        dt = time.perf_counter() - t0
        try:
            probs = check_result(call, r)
        except Exception as e:  # a fault of this checker, not of the reader: say so
            import traceback as _tb

            return Outcome("checker-error", type(e).__name__, str(e), seconds=dt,
                           traceback="".join(_tb.format_exception(type(e), e, e.__traceback__)[-4:]))
        if probs:
            return Outcome("invalid", "", "; ".join(probs[:3]), seconds=dt,
                           detail=f"{len(probs)} problem(s)")
        if isinstance(r, CliResult) and r.rc == 2:  # the CLI refused the input in one clean line
            return Outcome("hops", "exit 2", r.stderr.strip()[:2000], seconds=dt)
        return Outcome("ok", seconds=dt)
    except BaseException as e:  # noqa: BLE001 - that is the point
        dt = time.perf_counter() - t0
        tb = traceback.extract_tb(e.__traceback__)
        last = tb[-1] if tb else None
        where = f"{Path(last.filename).name}:{last.lineno} in {last.name}" if last else ""
        ours = [fr for fr in tb if "/hops_graph/" in fr.filename.replace(os.sep, "/")]
        if ours and ours[-1] is not last:
            fr = ours[-1]
            where += f" (from hops_graph/{fr.filename.replace(os.sep, '/').split('/hops_graph/')[-1]}:{fr.lineno} in {fr.name})"
        msg = str(e).replace(str(root), "<in>")
        if isinstance(e, HopsError):
            text = str(e)
            why = message_problem(text, msg)
            if why:
                return Outcome("bad-message", type(e).__name__, msg[:2000], where, seconds=dt, detail=why)
            return Outcome("hops", type(e).__name__, msg[:2000], where, seconds=dt)
        if isinstance(e, (KeyboardInterrupt, SystemExit)):
            raise
        status = "memory" if isinstance(e, MemoryError) else "exception"
        ftb = "".join(traceback.format_exception(type(e), e, e.__traceback__)[-8:])
        return Outcome(status, type(e).__name__, msg[:2000], where, ftb.replace(str(root), "<in>")[-6000:],
                       seconds=dt)
    finally:
        shutil.rmtree(root.parent, ignore_errors=True)
        shutil.rmtree(root.parent.parent / (root.parent.name + ".outside"), ignore_errors=True)


# ============================================================================ worker process
def _vm_size() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def _send(fd: int, obj) -> None:
    b = pickle.dumps(obj)
    os.write(fd, struct.pack("<Q", len(b)))
    view = memoryview(b)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _recv(fd: int, deadline: float | None = None):
    def read(n):
        chunks = []
        while n:
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([fd], [], [], left)[0]:
                    raise TimeoutError
            c = os.read(fd, min(n, 1 << 20))
            if not c:
                raise EOFError
            chunks.append(c)
            n -= len(c)
        return b"".join(chunks)

    (n,) = struct.unpack("<Q", read(8))
    return pickle.loads(read(n))


def worker_main(argv: list[str]) -> None:
    """``python fuzz_seeds.py --worker IN_FD OUT_FD BUDGET_BYTES``: answer jobs until EOF."""
    import logging
    import resource

    in_fd, out_fd, budget = int(argv[0]), int(argv[1]), int(argv[2])
    logging.disable(logging.WARNING)  # readers log warnings for accepted oddities
    import warnings

    warnings.simplefilter("ignore")
    t_start = time.perf_counter()
    import hops_graph.core.capture  # noqa: F401  - every import before the memory limit
    import hops_graph.io.importers  # noqa: F401
    import hops_graph.io.bvh  # noqa: F401
    import hops_graph.pipeline  # noqa: F401
    import open3d  # noqa: F401
    import scipy.spatial.transform  # noqa: F401
    import trimesh  # noqa: F401

    t_imports = time.perf_counter() - t_start
    workdir = Path(tempfile.mkdtemp(prefix="hops-fuzz-"))
    # warm up the lazy imports inside the readers on valid input
    for name in ("ireplica_object", "config"):
        t = TARGETS[name]
        run_one(t.call, seed_files(t), t.entry, workdir)
    if budget > 0:
        limit = _vm_size() + budget
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    _send(out_fd, ("ready", os.getpid(), str(workdir), t_imports, time.perf_counter() - t_start))
    try:
        while True:
            try:
                job = _recv(in_fd)
            except EOFError:
                break
            call, files, entry = job
            try:
                out = run_one(call, files, entry, workdir)
            except MemoryError:
                out = Outcome("memory", "MemoryError", "raised outside the reader (materializing the input)")
            _send(out_fd, out)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


class ReaderPool:
    """One worker subprocess running readers; restarted after a timeout or a crash."""

    def __init__(self, timeout_s: float = DEFAULT_TIMEOUT_S, memory_budget: int = DEFAULT_MEMORY_BUDGET,
                 startup_timeout_s: float = 120.0):
        self.timeout_s = timeout_s
        self.memory_budget = memory_budget
        self.startup_timeout_s = startup_timeout_s
        self.proc: subprocess.Popen | None = None
        self.restarts = 0
        self._workdir = Path(tempfile.gettempdir()) / "hops-fuzz-none"
        self._stderr = tempfile.TemporaryFile()

    def _start(self) -> None:
        job_r, job_w = os.pipe()
        res_r, res_w = os.pipe()
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
                   PYTHONDONTWRITEBYTECODE="1")
        tests_dir = str(Path(__file__).resolve().parent)
        env["PYTHONPATH"] = tests_dir + os.pathsep + env.get("PYTHONPATH", "")
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker", str(job_r), str(res_w),
             str(self.memory_budget)],
            pass_fds=(job_r, res_w), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
            stderr=self._stderr, env=env, cwd=tempfile.gettempdir())
        os.close(job_r)
        os.close(res_w)
        self._job_w, self._res_r = job_w, res_r
        try:
            msg = _recv(res_r, time.monotonic() + self.startup_timeout_s)
        except (EOFError, TimeoutError):
            self._stderr.seek(0)
            err = self._stderr.read().decode(errors="replace")[-3000:]
            self.close()
            raise RuntimeError(f"fuzz worker did not start:\n{err}")
        assert msg[0] == "ready", msg
        self._workdir = Path(msg[2])

    def _kill(self) -> int | None:
        if self.proc is None:
            return None
        if self.proc.poll() is None:
            self.proc.kill()
        rc = self.proc.wait()
        shutil.rmtree(self._workdir, ignore_errors=True)  # left behind by a killed worker
        for fd in (self._job_w, self._res_r):
            try:
                os.close(fd)
            except OSError:
                pass
        self.proc = None
        return rc

    def run(self, example: Example, call: str | None = None) -> Outcome:
        t = TARGETS[example.target]
        if self.proc is None:
            self._start()
        t0 = time.monotonic()
        try:
            _send(self._job_w, (call or t.call, example.files, t.entry))
            return _recv(self._res_r, t0 + self.timeout_s)
        except TimeoutError:
            self._kill()
            self.restarts += 1
            self._start()
            return Outcome("timeout", "", f"no answer within {self.timeout_s:g} s (worker killed)",
                           seconds=time.monotonic() - t0)
        except (EOFError, BrokenPipeError):
            rc = self._kill()
            self.restarts += 1
            self._start()
            how = f"signal {-rc}" if rc is not None and rc < 0 else f"exit code {rc}"
            return Outcome("crash", "", f"the worker died ({how})", seconds=time.monotonic() - t0)

    def close(self) -> None:
        if self.proc is not None:
            try:
                os.close(self._job_w)  # EOF: the worker cleans up and exits
                self.proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                pass
            self._kill()
        self._stderr.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


if __name__ == "__main__" and len(sys.argv) > 1 and sys.argv[1] == "--worker":
    import fuzz_seeds  # this file again, under its module name (pickled classes must match)

    fuzz_seeds.worker_main(sys.argv[2:])
