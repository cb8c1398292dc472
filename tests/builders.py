"""Small input builders shared by the tests and ``tools/bad_inputs.py`` (not a test module).

Imported as ``from builders import ...``: the tests find it as they find ``conftest`` (pytest puts
``tests/`` on ``sys.path``), the tools put ``tests/`` on ``sys.path`` themselves.

- BVH text: :func:`joint` and :func:`bvh_text` write a hierarchy byte for byte as the tests spell
  it (indent, offsets and channel names as given); :data:`HANDS_BVH_HEAD` is the four-joint
  skeleton (Hips, Head, LeftHand, RightHand) up to ``MOTION``; :func:`bvh` writes it with ``n``
  frames, :func:`deep_bvh` a chain nested ``n`` deep.
- Foreign-format sources: :func:`aria_csv`, :func:`tum`, :func:`hps_pickle`, :func:`amass`; a gzip
  bomb :func:`points_gz_bomb`; raw ``.npy`` bytes :func:`npy` and :func:`npy_header`.
- Edits of a capture folder: :func:`load_npz`, :func:`rewrite_npz`, :func:`edit_json`.
- A solver that always raises, for the bench tests: :data:`FAILING_SOLVER` and
  :func:`failing_solver_registered`.
"""
from __future__ import annotations

import gzip
import io
import json
import pickle
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from hops_graph import solvers

# ----------------------------------------------------------------------------- BVH text
#: The channels of a BVH joint that only rotates, and of a root that also moves.
ROT_ZXY = "Zrotation Xrotation Yrotation"
ROOT_ZXY = "Xposition Yposition Zposition " + ROT_ZXY


class Joint(NamedTuple):
    """One BVH joint: ``offset`` and ``channels`` as the file spells them; ``end``: the offset of
    its End Site, or None."""

    name: str
    offset: str
    channels: str
    children: tuple
    end: str | None


def joint(name: str, offset: str, *children: Joint, channels: str = ROT_ZXY, end: str | None = None) -> Joint:
    """A BVH joint with its children (see :class:`Joint`)."""
    return Joint(name, offset, channels, children, end)


def _joint_lines(j: Joint, depth: int, indent: str, keyword: str) -> list[str]:
    pad, inner = indent * depth, indent * (depth + 1)
    lines = [f"{pad}{keyword} {j.name}", pad + "{", f"{inner}OFFSET {j.offset}",
             f"{inner}CHANNELS {len(j.channels.split())} {j.channels}"]
    for child in j.children:
        lines += _joint_lines(child, depth + 1, indent, "JOINT")
    if j.end is not None:
        lines += [f"{inner}End Site", inner + "{", f"{inner}{indent}OFFSET {j.end}", inner + "}"]
    return lines + [pad + "}"]


def bvh_text(root: Joint, frame_time: float | None = None, rows: list[str] | tuple[str, ...] = (),
             indent: str = "  ") -> str:
    """The BVH file of the hierarchy ``root``; up to ``MOTION\\n`` when ``frame_time`` is None,
    else with ``Frames``, ``Frame Time`` and the motion ``rows`` (one string a frame)."""
    text = "\n".join(["HIERARCHY", *_joint_lines(root, 0, indent, "ROOT"), "MOTION"]) + "\n"
    if frame_time is None:
        return text
    return text + f"Frames: {len(rows)}\nFrame Time: {frame_time}\n" + "".join(r + "\n" for r in rows)


def hands_skeleton(head_end: str | None = None) -> Joint:
    """Hips (6 channels) with Head, LeftHand and RightHand (cm, y up); ``head_end``: the Head's End Site."""
    return joint("Hips", "0 0 0", joint("Head", "0 70 0", end=head_end), joint("LeftHand", "60 50 0"),
                 joint("RightHand", "-60 50 0"), channels=ROOT_ZXY)


#: The four-joint skeleton up to ``MOTION\n`` (append ``Frames:``, ``Frame Time:`` and 15 values a frame).
HANDS_BVH_HEAD = bvh_text(hands_skeleton())


def bvh(path: Path, n: int = 60, dt: float = 0.05) -> Path:
    """``n`` frames of :data:`HANDS_BVH_HEAD` at ``dt`` s: the root walks 0.01 cm and turns 1 deg a frame."""
    frames = [f"{0.01 * i:.3f} 95 0 {i % 30} 0 0 0 0 0 0 0 0 0 0 0" for i in range(n)]
    path.write_text(HANDS_BVH_HEAD + f"Frames: {n}\nFrame Time: {dt}\n" + "\n".join(frames) + "\n")
    return path


def deep_bvh(path: Path, n: int = 5000) -> Path:
    """A chain of ``n`` joints, each nested in the one before, and one frame of zeros."""
    lines = ["HIERARCHY", "ROOT J0", "{", "OFFSET 0 0 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    for i in range(1, n):
        lines += [f"JOINT J{i}", "{", "OFFSET 0 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation"]
    lines += ["}"] * n + ["MOTION", "Frames: 1", "Frame Time: 0.1", " ".join(["0"] * 3 * n)]
    path.write_text("\n".join(lines) + "\n")
    return path


# ----------------------------------------------------------------------------- foreign-format sources
def aria_csv(path: Path, n: int = 3000, t0_us: int = 149_202_610, rate_hz: float = 1000.0) -> Path:
    """An Aria MPS ``closed_loop_trajectory.csv``: ``n`` rows at ``rate_hz`` from ``t0_us`` µs."""
    from scipy.spatial.transform import Rotation

    rows = ["graph_uid,tracking_timestamp_us,utc_timestamp_ns,tx_world_device,ty_world_device,"
            "tz_world_device,qx_world_device,qy_world_device,qz_world_device,qw_world_device,quality_score"]
    for i in range(n):
        q = Rotation.from_rotvec([0, 0, 0.001 * i]).as_quat()
        rows.append(f"g,{int(t0_us + i * 1e6 / rate_hz)},0,{0.001 * i:.6f},0.5,1.6,"
                    + ",".join(f"{x:.9f}" for x in q) + ",0.5")
    path.write_text("\n".join(rows) + "\n")
    return path


def tum(path: Path, n: int = 31, t0: float = 1311868163.8697, dt: float = 0.1) -> Path:
    """A TUM trajectory: ``n`` lines ``t tx ty tz qx qy qz qw`` every ``dt`` s from ``t0``."""
    path.write_text("\n".join(f"{t0 + dt * i:.4f} {0.1 * i:.4f} 1.0 1.5 0 0 0 1" for i in range(n)) + "\n")
    return path


def hps_pickle(path: Path, n: int = 30) -> Path:
    """An HPS motion pickle of ``n`` frames (``poses`` (n,72), ``transes`` (n,3)), seed 0."""
    rng = np.random.default_rng(0)
    with open(path, "wb") as f:
        pickle.dump({"poses": rng.normal(0, 0.3, (n, 72)), "transes": rng.normal(0, 0.5, (n, 3))}, f)
    return path


def amass(path: Path, n: int = 20, **over) -> Path:
    """An AMASS ``.npz`` of ``n`` frames at 60 Hz (seed 1); ``over`` replaces or adds keys."""
    rng = np.random.default_rng(1)
    d = {"poses": rng.normal(0, 0.3, (n, 72)), "trans": rng.normal(0, 0.5, (n, 3)), "mocap_framerate": 60.0}
    d.update(over)
    np.savez(path, **d)
    return path


def points_gz_bomb(path: Path) -> Path:
    """An Aria ``global_points.csv.gz`` of ~1 MB that unpacks to 1 GB: the header, then 100 gzip
    members of 10 MB of one row each."""
    line = b"1,g,0.1,0.2,0.3,0.01,0.01\n"
    member = gzip.compress(line * (10 * 1024**2 // len(line)), compresslevel=9)
    with open(path, "wb") as f:
        f.write(gzip.compress(b"uid,graph_uid,px_world,py_world,pz_world,inv_dist_std,dist_std\n"))
        for _ in range(100):
            f.write(member)
    return path


def npy(a: np.ndarray) -> bytes:
    """The bytes of ``a`` as a ``.npy`` file."""
    b = io.BytesIO()
    np.save(b, a)
    return b.getvalue()


def npy_header(shape, descr="<f8") -> bytes:
    """A ``.npy`` header (format 1.0) claiming ``shape`` and ``descr``, without the data."""
    b = io.BytesIO()
    np.lib.format.write_array_header_1_0(b, {"descr": descr, "fortran_order": False, "shape": shape})
    return b.getvalue()


# ----------------------------------------------------------------------------- capture-folder edits
def load_npz(path: Path) -> dict[str, np.ndarray]:
    """Every array of one ``.npz`` (no pickles)."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def rewrite_npz(path: Path, **changes) -> None:
    """Rewrite one .npz with some keys replaced (a value of None deletes the key)."""
    d = load_npz(path)
    for k, v in changes.items():
        if v is None:
            d.pop(k)
        else:
            d[k] = v
    np.savez(path, **d)


def edit_json(path: Path, fn, indent: int | None = None) -> None:
    """Load a JSON file, let ``fn`` change the object in place, write it back (``indent``: as
    :func:`json.dumps`)."""
    d = json.loads(path.read_text())
    fn(d)
    path.write_text(json.dumps(d, indent=indent))


# ----------------------------------------------------------------------------- a failing solver
FAILING = "bench-test-failing"
FAIL_MESSAGE = "this solver always fails (test)"


@dataclass(frozen=True)
class _NoConfig:
    """The failing solver has no settings."""


def _always_fail(capture, config):
    from hops_graph.errors import SolverError

    raise SolverError(FAIL_MESSAGE)


FAILING_SOLVER = solvers.Solver(FAILING, _NoConfig, _always_fail, "raises on every capture (test)")


@contextmanager
def failing_solver_registered():
    """Register :data:`FAILING_SOLVER` as :data:`FAILING` (found by module name, also in spawned
    workers); restore the registry as it was on exit. Yields the name."""
    saved = dict(solvers._REGISTRY)
    solvers.register(FAILING, __name__, "FAILING_SOLVER")
    try:
        yield FAILING
    finally:
        solvers._REGISTRY.clear()
        solvers._REGISTRY.update(saved)
