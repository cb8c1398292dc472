"""BVH reader: a Biovision Hierarchy file as the format's body stream (``body.npz`` keys).

:func:`read_bvh` parses the ``HIERARCHY`` (``ROOT`` / ``JOINT`` / ``End Site``, ``OFFSET``,
``CHANNELS`` in any order and count) and the ``MOTION`` block (``Frames``, ``Frame Time``, one
line of numbers per frame) and returns a :class:`BvhMotion` whose ``body`` is a
:class:`~hops_graph.core.capture.BodyStream` in the format's conventions (metres, seconds, radians,
z up). Every fault raises :class:`~hops_graph.errors.CaptureError` naming the file and the line.

Conventions:

- **Joints.** ``ROOT`` and ``JOINT`` entries in depth-first (file) order, so ``parents[j] < j``;
  ``End Site`` entries are not joints. Offsets are the ``OFFSET`` lines; the root's offset is
  folded into ``root_translation`` (the format's root offset is zero).
- **Rotations.** A joint's rotation channels, in the order they are listed, are intrinsic
  rotations in degrees: ``R = R_c1(a1) @ R_c2(a2) @ R_c3(a3)`` (``Zrotation Yrotation Xrotation``
  is scipy's ``from_euler("ZYX", ...)``). Any number of rotation channels is accepted.
- **Positions.** The root's position channels (any order, any subset) give the root position in
  the parent (world) frame, added to the root's ``OFFSET``. Position channels of other joints
  are parsed but their variation is ignored (the format has fixed bone offsets): a warning is
  logged and the joint's ``OFFSET`` is used.
- **Axes.** ``up="y"`` (the BVH custom) maps a file vector ``(x, y, z)`` to ``(z, x, y)`` in
  ours, by the proper rotation :data:`Y_UP_TO_Z_UP`: offsets and translations become ``C @ v``
  and every local rotation ``C @ R @ C.T``. A body that faces +z in the file then faces +x, as
  the default skeleton does. ``up="z"`` keeps the file's axes.
- **Units.** See :func:`choose_scale`. An explicit ``scale`` (metres per file unit) overrides.
- **Time.** ``t = arange(N) * frame_time``.
- **Roles.** See :func:`find_roles`.
"""
from __future__ import annotations

import logging
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from .. import limits
from ..core.capture import ROLES, BodyStream
from ..errors import CaptureError, ConfigError

log = logging.getLogger(__name__)

#: The proper rotation taking y-up file axes to the format's z-up axes: ours = C @ bvh, i.e.
#: ours_x = bvh_z, ours_y = bvh_x, ours_z = bvh_y.
Y_UP_TO_Z_UP = np.array([[0.0, 0.0, 1.0],
                         [1.0, 0.0, 0.0],
                         [0.0, 1.0, 0.0]])

#: Candidate units, metres per file unit: metre, centimetre, inch, and the CMU database's unit.
SCALE_CANDIDATES: dict[str, float] = {"m": 1.0, "cm": 0.01, "inch": 0.0254, "cmu": 0.0564}
#: Plausible body height range (m) used by the automatic unit choice, and its preferred value.
PLAUSIBLE_HEIGHT = (1.2, 2.2)
TYPICAL_HEIGHT = 1.7
#: Stature as a multiple of the vertical extent of the skeleton (the head allowance). Without
#: End Sites the extent runs from the lowest joint (toe or ankle, 0.0-0.04 H) to the top joint
#: (the head joint, 0.80-0.90 H depending on the rig); with End Sites it includes them (the
#: head's End Site sits between the head joint and the crown).
HEAD_ALLOWANCE = 1.12
HEAD_ALLOWANCE_WITH_END_SITES = 1.06

_CHANNELS = {"xposition": ("pos", 0), "yposition": ("pos", 1), "zposition": ("pos", 2),
             "xrotation": ("rot", 0), "yrotation": ("rot", 1), "zrotation": ("rot", 2)}
_AXES = "XYZ"
#: Limits of the HIERARCHY (hops_graph.limits): joints, and the deepest chain of nested joints.
MAX_BVH_JOINTS = limits.MAX_BVH_JOINTS
MAX_BVH_DEPTH = limits.MAX_BVH_DEPTH
#: Largest BVH file read, bytes (an hour of a 60-joint clip at 120 Hz is about 600 MB).
MAX_BVH_BYTES = 1024**3
_TOKEN = re.compile(r"[{}]|[^\s{}]+")


@dataclass
class BvhMotion:
    """A BVH clip read into the format's conventions.

    ``body``: the motion as a body stream (m, s, rad, z up); ``roles``: joint name for each of
    ``root``, ``head``, ``left_hand``, ``right_hand``; ``frame_time``: s per frame, as in the
    file; ``source``: the file read; ``scale``: metres per file unit that was applied.
    """

    body: BodyStream
    roles: dict[str, str]
    frame_time: float
    source: Path
    scale: float


@dataclass
class _Joint:
    name: str
    parent: int
    line: int
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # (kind, axis, column) per channel, in the listed order
    channels: list[tuple[str, int, int]] = field(default_factory=list)


class _Hierarchy:
    """The parsed ``HIERARCHY`` block."""

    def __init__(self):
        self.joints: list[_Joint] = []
        self.end_sites: list[tuple[int, np.ndarray]] = []  # (parent joint, offset)
        self.n_channels = 0
        self.end_line = 0  # 1-based line of the ROOT block's closing brace


# ----------------------------------------------------------------------------- parsing
def _lines(text: str) -> list[str]:
    """Split on CRLF, LF or CR (and any mix of them)."""
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


class _Tokens:
    """Header tokens with their 1-based line numbers; braces are tokens of their own."""

    def __init__(self, lines: list[str], path: Path, end_line: int):
        self.path = path
        self.items: list[tuple[str, int]] = []
        for k, line in enumerate(lines):
            self.items.extend((tok, k + 1) for tok in _TOKEN.findall(line))
        self.i = 0
        self.end_line = end_line

    def fail(self, line: int, message: str):
        raise CaptureError(self.path, f"line {line}: {message}")

    def peek(self) -> tuple[str, int] | None:
        return self.items[self.i] if self.i < len(self.items) else None

    def next(self, what: str) -> tuple[str, int]:
        if self.i >= len(self.items):
            self.fail(self.end_line, f"HIERARCHY ends early: expected {what}")
        tok = self.items[self.i]
        self.i += 1
        return tok

    def expect(self, word: str) -> int:
        tok, line = self.next(f"'{word}'")
        if tok.lower() != word.lower():
            self.fail(line, f"expected '{word}', got '{tok}'")
        return line

    def rest_of_line(self, line: int) -> list[str]:
        """Tokens that follow on ``line`` up to (not including) a brace."""
        out = []
        while self.i < len(self.items) and self.items[self.i][1] == line \
                and self.items[self.i][0] not in "{}":
            out.append(self.items[self.i][0])
            self.i += 1
        return out

    def number(self, what: str) -> float:
        tok, line = self.next(what)
        try:
            v = float(tok)
        except ValueError:
            self.fail(line, f"expected a number for {what}, got '{tok}'")
        if not np.isfinite(v):
            self.fail(line, f"{what} must be finite, got '{tok}'")
        return v


def _parse_hierarchy(lines: list[str], path: Path, end_line: int,
                     trailing_ok: bool = False) -> _Hierarchy:
    toks = _Tokens(lines, path, end_line)
    h = _Hierarchy()
    first = toks.peek()
    if first is None:
        toks.fail(end_line, "no HIERARCHY block (the file is empty)")
    toks.expect("HIERARCHY")
    tok = toks.next("'ROOT'")
    if tok[0].upper() != "ROOT":
        toks.fail(tok[1], f"expected 'ROOT', got '{tok[0]}'")
    _parse_joints(toks, h, tok[1])
    extra = toks.peek()
    h.end_line = toks.items[toks.i - 1][1]
    if extra is not None and not trailing_ok:
        if extra[0].upper() == "ROOT":
            toks.fail(extra[1], "a second ROOT: only one skeleton tree per file is supported")
        toks.fail(extra[1], f"unexpected '{extra[0]}' after the ROOT block")
    return h


@dataclass
class _Open:
    """A joint whose block is being parsed (the parser keeps a stack of them, not the call stack)."""

    index: int
    line: int
    seen_offset: bool = False
    seen_channels: bool = False


def _parse_joints(toks: _Tokens, h: _Hierarchy, root_line: int) -> None:
    """The ROOT block and every JOINT in it, iteratively: at most :data:`MAX_BVH_JOINTS` joints
    nested at most :data:`MAX_BVH_DEPTH` deep (a file of 5000 nested joints is refused at the
    line of the first joint beyond the limit)."""
    names: set[str] = set()
    stack: list[_Open] = []

    def open_joint(parent: int, line: int) -> None:
        if len(h.joints) >= MAX_BVH_JOINTS:
            toks.fail(line, f"more than {MAX_BVH_JOINTS} joints (hops_graph.limits.MAX_BVH_JOINTS)")
        if len(stack) >= MAX_BVH_DEPTH:
            toks.fail(line, f"joints nested deeper than {MAX_BVH_DEPTH} levels (hops_graph.limits.MAX_BVH_DEPTH)")
        name_tokens = toks.rest_of_line(line)
        if not name_tokens:
            toks.fail(line, "joint has no name")
        name = " ".join(name_tokens)
        if name in names:
            toks.fail(line, f"joint name '{name}' repeats (joint names must be unique)")
        names.add(name)
        stack.append(_Open(len(h.joints), line))
        h.joints.append(_Joint(name, parent, line))
        toks.expect("{")

    open_joint(-1, root_line)
    while stack:
        cur = stack[-1]
        joint = h.joints[cur.index]
        name = joint.name
        tok, tline = toks.next(f"'}}' closing joint '{name}' (line {cur.line})")
        word = tok.upper()
        if word == "OFFSET":
            joint.offset = np.array([toks.number("OFFSET x"), toks.number("OFFSET y"),
                                     toks.number("OFFSET z")])
            cur.seen_offset = True
        elif word == "CHANNELS":
            if cur.seen_channels:
                toks.fail(tline, f"joint '{name}' has a second CHANNELS line")
            cur.seen_channels = True
            ctok, cline = toks.next("the channel count")
            try:
                count = int(ctok)
            except ValueError:
                toks.fail(cline, f"expected the channel count (an integer), got '{ctok[:40]}'")
            if count < 0:
                toks.fail(cline, f"channel count must be >= 0, got {count}")
            listed = toks.rest_of_line(cline)
            if len(listed) != count:
                toks.fail(tline, f"CHANNELS {count} but {len(listed)} channel names follow on "
                                 "the line")
            for ch in listed:
                spec = _CHANNELS.get(ch.lower())
                if spec is None:
                    toks.fail(tline, f"unknown channel '{ch[:40]}' (expected one of Xposition, "
                                     "Yposition, Zposition, Xrotation, Yrotation, Zrotation)")
                joint.channels.append((spec[0], spec[1], h.n_channels))
                h.n_channels += 1
        elif word == "JOINT":
            open_joint(cur.index, tline)
        elif word == "END":
            toks.rest_of_line(tline)  # "Site" (and anything else on the line)
            toks.expect("{")
            toks.expect("OFFSET")
            off = np.array([toks.number("OFFSET x"), toks.number("OFFSET y"),
                            toks.number("OFFSET z")])
            toks.expect("}")
            h.end_sites.append((cur.index, off))
        elif tok == "}":
            if not cur.seen_offset:
                toks.fail(cur.line, f"joint '{name}' has no OFFSET")
            stack.pop()
        else:
            toks.fail(tline, f"unexpected '{tok[:40]}' in joint '{name}' (expected OFFSET, "
                             "CHANNELS, JOINT, End Site or '}')")


def _find_motion(lines: list[str], path: Path) -> tuple[int, int, float, int, int]:
    """Locate MOTION; returns (motion line index, Frames, Frame Time, index of the first frame
    line, 1-based line of ``Frames:``)."""
    motion = next((k for k, ln in enumerate(lines) if ln.strip().upper() == "MOTION"), None)
    if motion is None:
        raise CaptureError(path, f"line {len(lines)}: no MOTION block (the file ends after the "
                                 "HIERARCHY)")

    def next_nonblank(k: int, what: str) -> int:
        while k < len(lines) and not lines[k].strip():
            k += 1
        if k >= len(lines):
            raise CaptureError(path, f"line {len(lines)}: file ends before {what}")
        return k

    k = next_nonblank(motion + 1, "'Frames:'")
    m = re.match(r"\s*frames\s*:\s*(\S*)\s*$", lines[k], re.IGNORECASE)
    if m is None:
        raise CaptureError(path, f"line {k + 1}: expected 'Frames: <count>', got "
                                 f"'{lines[k].strip()[:60]}'")
    try:
        if len(m.group(1)) > 30:
            raise ValueError
        n = int(m.group(1))
    except ValueError:
        raise CaptureError(path, f"line {k + 1}: Frames must be an integer, got "
                                 f"'{m.group(1)[:40]}'") from None
    if n <= 0:
        raise CaptureError(path, f"line {k + 1}: Frames must be at least 1, got {n}")
    if n > limits.MAX_FRAMES:
        raise CaptureError(path, f"line {k + 1}: Frames: {n} is more than the limit of {limits.MAX_FRAMES} "
                                 "(hops_graph.limits.MAX_FRAMES)")
    frames_line = k + 1
    k = next_nonblank(k + 1, "'Frame Time:'")
    m = re.match(r"\s*frame\s+time\s*:\s*(\S*)\s*$", lines[k], re.IGNORECASE)
    if m is None:
        raise CaptureError(path, f"line {k + 1}: expected 'Frame Time: <seconds>', got "
                                 f"'{lines[k].strip()[:60]}'")
    try:
        dt = float(m.group(1))
    except ValueError:
        raise CaptureError(path, f"line {k + 1}: Frame Time must be a number, got "
                                 f"'{m.group(1)[:40]}'") from None
    if not np.isfinite(dt) or dt <= 0:
        raise CaptureError(path, f"line {k + 1}: Frame Time must be a positive number of "
                                 f"seconds, got {m.group(1)[:40]}")
    if not limits.MIN_RATE_HZ <= 1.0 / dt <= limits.MAX_RATE_HZ:
        raise CaptureError(path, f"line {k + 1}: Frame Time {dt:g} s is a rate of {1.0 / dt:g} Hz, outside "
                                 f"{limits.MIN_RATE_HZ:g} to {limits.MAX_RATE_HZ:g} Hz")
    if n * dt > limits.MAX_DURATION_S:
        raise CaptureError(path, f"line {k + 1}: {n} frames of {dt:g} s last {n * dt:.6g} s, more than the "
                                 f"limit of {limits.MAX_DURATION_S:g} s (hops_graph.limits.MAX_DURATION_S)")
    return motion, n, dt, k + 1, frames_line


def _parse_frames(lines: list[str], start: int, n: int, n_channels: int, path: Path,
                  frames_line: int) -> np.ndarray:
    """The (n, n_channels) frame values from ``lines[start:]`` (blank lines are skipped)."""
    index = [k for k in range(start, len(lines)) if lines[k].strip()]
    if len(index) > n:
        raise CaptureError(path, f"line {index[n] + 1}: Frames: {n} (line {frames_line}) but "
                                 f"{len(index)} frame lines follow")
    if len(index) < n:
        last = index[-1] + 1 if index else start
        raise CaptureError(path, f"line {last}: Frames: {n} (line {frames_line}) but the file "
                                 f"ends here, after {len(index)} frame lines")
    if n * n_channels > limits.MAX_ARRAY_ELEMENTS:
        limits.check_elements(n * n_channels, path)
    rows = [lines[k].split() for k in index]
    counts = np.fromiter((len(r) for r in rows), dtype=np.int64, count=n)
    bad = np.flatnonzero(counts != n_channels)
    if len(bad):
        f = int(bad[0])
        raise CaptureError(path, f"line {index[f] + 1}: expected {n_channels} values (the "
                                 f"HIERARCHY's channel count), got {counts[f]}", frame=f)
    flat = [tok for r in rows for tok in r]
    try:
        values = np.array(flat, dtype=np.float64).reshape(n, n_channels)
    except ValueError:
        for f, r in enumerate(rows):
            for c, tok in enumerate(r):
                try:
                    np.array([tok], dtype=np.float64)
                except ValueError:
                    raise CaptureError(path, f"line {index[f] + 1}: value {c + 1} is not a "
                                             f"number: '{tok[:40]}'", frame=f) from None
        raise CaptureError(path, f"lines {index[0] + 1}-{index[-1] + 1}: frame values are not "
                                 "numbers") from None
    finite = np.isfinite(values)
    if not finite.all():
        f = int(np.argmax(~finite.all(axis=1)))
        c = int(np.argmax(~finite[f]))
        raise CaptureError(path, f"line {index[f] + 1}: value {c + 1} is not finite: "
                                 f"'{rows[f][c][:40]}'", frame=f)
    return values


# ----------------------------------------------------------------------------- motion
def _local_rotations(joints: list[_Joint], values: np.ndarray) -> np.ndarray:
    """Local rotation matrices (N,J,3,3) in file axes from the rotation channels."""
    N, J = values.shape[0], len(joints)
    R = np.broadcast_to(np.eye(3), (N, J, 3, 3)).copy()
    for j, joint in enumerate(joints):
        rot = [(axis, col) for kind, axis, col in joint.channels if kind == "rot"]
        if not rot:
            continue
        seq = "".join(_AXES[a] for a, _ in rot)
        angles = values[:, [c for _, c in rot]]
        if len(seq) <= 3 and all(seq[i] != seq[i + 1] for i in range(len(seq) - 1)):
            R[:, j] = Rotation.from_euler(seq, angles, degrees=True).as_matrix()
        else:  # more than 3 channels, or the same axis twice in a row: compose one by one
            acc = Rotation.identity(N)
            for k, axis in enumerate(seq):
                acc = acc * Rotation.from_euler(axis, angles[:, k], degrees=True)
            R[:, j] = acc.as_matrix()
    return R


def _root_position(joint: _Joint, values: np.ndarray) -> np.ndarray:
    pos = np.broadcast_to(joint.offset, (values.shape[0], 3)).copy()
    for kind, axis, col in joint.channels:
        if kind == "pos":
            pos[:, axis] += values[:, col]
    return pos


def _vertical_extent(points: np.ndarray, up_axis: int) -> np.ndarray:
    """Max minus min of the up coordinate over the points (..., P, 3) -> (...)."""
    z = points[..., up_axis]
    return z.max(axis=-1) - z.min(axis=-1)


def choose_scale(heights_units: list[float], path: Path | str = "") -> float:
    """Metres per file unit chosen among :data:`SCALE_CANDIDATES` from body-height estimates.

    The rule: take the estimates in order (rest pose first, then the median standing height
    over the frames); for the first estimate for which some candidate gives a height inside
    :data:`PLAUSIBLE_HEIGHT` (1.2-2.2 m), return the candidate inside the range closest (in
    ratio) to :data:`TYPICAL_HEIGHT`. If no estimate works, return the candidate whose height
    is closest in ratio to :data:`TYPICAL_HEIGHT` and log a warning.
    """
    lo, hi = PLAUSIBLE_HEIGHT
    good = [h for h in heights_units if np.isfinite(h) and h > 0]
    if not good:
        log.warning("%s: the skeleton has no vertical extent; assuming metres", path)
        return 1.0
    for h in good:
        inside = [s for s in SCALE_CANDIDATES.values() if lo <= h * s <= hi]
        if inside:
            return min(inside, key=lambda s: abs(np.log(h * s / TYPICAL_HEIGHT)))
    h = good[0]
    s = min(SCALE_CANDIDATES.values(), key=lambda s: abs(np.log(h * s / TYPICAL_HEIGHT)))
    log.warning("%s: no unit makes the body height plausible (%s-%s m); using %g m per unit "
                "(height %.2f m); give the unit with --opt scale=METRES_PER_UNIT", path, lo, hi, s, h * s)
    return s


def _height_estimates(h: _Hierarchy, R_local: np.ndarray, root_pos: np.ndarray,
                      up_axis: int) -> list[float]:
    """Body height estimates in file units: rest pose, then the median over the frames."""
    from ..core.kinematics import forward_kinematics_matrices

    parents = np.array([j.parent for j in h.joints])
    offsets = np.array([j.offset for j in h.joints])
    offsets[0] = 0.0
    allowance = HEAD_ALLOWANCE_WITH_END_SITES if h.end_sites else HEAD_ALLOWANCE

    def with_end_sites(x, Rw):
        if not h.end_sites:
            return x
        ends = [x[..., p, :] + np.einsum("...ij,j->...i", Rw[..., p, :, :], off)
                for p, off in h.end_sites]
        return np.concatenate([x, np.stack(ends, axis=-2)], axis=-2)

    J = len(h.joints)
    x0, R0 = forward_kinematics_matrices(parents, offsets, np.broadcast_to(np.eye(3), (J, 3, 3)),
                                         np.zeros(3))
    estimates = [float(_vertical_extent(with_end_sites(x0, R0), up_axis)) * allowance]
    step = max(1, R_local.shape[0] // 200)  # a subsample is enough for a median
    x, Rw = forward_kinematics_matrices(parents, offsets, R_local[::step], root_pos[::step])
    estimates.append(float(np.median(_vertical_extent(with_end_sites(x, Rw), up_axis))) * allowance)
    return estimates


# ----------------------------------------------------------------------------- roles
def _side_and_part(name: str) -> tuple[str | None, str]:
    """('left' | 'right' | None, the rest) from a joint name, case-insensitive.

    Copes with ``LeftHand``, ``left_wrist``, ``L_Wrist``, ``lhand``, ``mixamorig:LeftHand``,
    ``hand_l`` / ``Hand.L``.
    """
    n = name.lower().split(":")[-1]
    for side, full, short in (("left", "left", "l"), ("right", "right", "r")):
        m = re.match(rf"^{full}[\s_.\-]?(.+)$", n) or re.match(rf"^{short}[\s_.\-]?(.+)$", n)
        if m and re.sub(r"[^a-z0-9]", "", m.group(1)) in _PARTS:
            return side, re.sub(r"[^a-z0-9]", "", m.group(1))
        m = re.match(rf"^(.+?)[\s_.\-]({full}|{short})$", n)
        if m and re.sub(r"[^a-z0-9]", "", m.group(1)) in _PARTS:
            return side, re.sub(r"[^a-z0-9]", "", m.group(1))
    return None, re.sub(r"[^a-z0-9]", "", n)


_PARTS = {"wrist", "hand"}


def find_roles(joint_names: tuple[str, ...] | list[str], parents: np.ndarray,
               path: Path | str = "", roles: dict[str, str] | None = None) -> dict[str, str]:
    """Joint names for the roles ``root``, ``head``, ``left_hand``, ``right_hand``.

    ``root`` is joint 0. ``head`` is a joint named ``head`` (case-insensitive, ignoring a
    ``namespace:`` prefix), else the deepest joint whose name contains ``head``, else the
    deepest one named or containing ``neck``. ``left_hand`` / ``right_hand`` prefer a wrist
    (``LeftWrist``, ``l_wrist``, ``lwrist``, ``wrist_l``) and fall back to a hand (``LeftHand``,
    ``lhand``, ``hand_l``). ``roles`` overrides any of them (names must exist). A role that
    cannot be found raises :class:`CaptureError`.
    """
    names = list(joint_names)
    depth = np.zeros(len(names), dtype=int)
    for j in range(1, len(names)):
        depth[j] = depth[parents[j]] + 1
    out: dict[str, str] = {"root": names[0]}
    bare = [re.sub(r"[^a-z0-9]", "", n.lower().split(":")[-1]) for n in names]

    def deepest(idx: list[int]) -> str | None:
        return names[max(idx, key=lambda j: (depth[j], -j))] if idx else None

    head = next((names[j] for j, b in enumerate(bare) if b == "head"), None)
    head = head or deepest([j for j, b in enumerate(bare) if "head" in b and "end" not in b])
    head = head or next((names[j] for j, b in enumerate(bare) if b == "neck"), None)
    head = head or deepest([j for j, b in enumerate(bare) if "neck" in b])
    if head is not None:
        out["head"] = head
    sp = [_side_and_part(n) for n in names]
    for side in ("left", "right"):
        for part in ("wrist", "hand"):
            hit = [j for j, (s, p) in enumerate(sp) if s == side and p == part]
            if hit:
                out[f"{side}_hand"] = names[min(hit, key=lambda j: (depth[j], j))]
                break
    for role, joint in (roles or {}).items():
        if role not in ROLES:
            raise CaptureError(path, f"--opt role.{role}: unknown role '{role}' (roles: {', '.join(ROLES)})")
        if joint not in names:
            raise CaptureError(path, f"--opt role.{role}={joint}: the file has no joint '{joint}' (joints: "
                                     f"{_joint_list(names)})")
        out[role] = joint
    for role in ROLES:
        if role not in out:
            raise CaptureError(path, f"cannot find a joint for role '{role}' by name (joints: "
                                     f"{_joint_list(names)}); name it with --opt role.{role}=JOINT")
    return {role: out[role] for role in ROLES}


# ----------------------------------------------------------------------------- reader
def read_bvh(path: str | Path, scale: float | None = None, up: str = "y",
             roles: dict[str, str] | None = None) -> BvhMotion:
    """Read a BVH file as a body stream in metres, seconds, radians, z up.

    ``scale``: metres per file unit; None chooses it automatically (:func:`choose_scale`).
    ``up``: the file's up axis, ``"y"`` (converted to z up by :data:`Y_UP_TO_Z_UP`) or ``"z"``
    (kept). ``roles``: optional joint names overriding the role guess (:func:`find_roles`).
    Raises :class:`CaptureError` naming the file and line on any fault.
    """
    path = Path(path)
    up = up.lower() if isinstance(up, str) else up
    if up not in ("y", "z"):
        raise ConfigError(f"--up: expected y or z, got {str(up)[:40]!r}")
    if scale is not None and (isinstance(scale, bool) or not isinstance(scale, (int, float, np.number))
                              or not (np.isfinite(scale) and scale > 0)):
        raise ConfigError(f"--opt scale: expected a positive number of metres per file unit, got "
                          f"{str(scale)[:40]!r}")
    if not path.is_file():
        raise CaptureError(path, "no such BVH file" if not path.exists() else
                           "is not a file but a folder" if path.is_dir() else "is not a regular file")
    try:
        size = path.stat().st_size
        if size > MAX_BVH_BYTES:
            raise CaptureError(path, f"is {size / 1024**2:.4g} MiB, more than the limit of "
                                     f"{MAX_BVH_BYTES / 1024**2:g} MiB for a BVH file (hops_graph.io.bvh.MAX_BVH_BYTES)")
        raw = path.read_bytes()
    except OSError as e:
        raise CaptureError(path, f"cannot be read: {e.strerror or e}") from None
    try:
        return _read_bvh_text(path, raw, scale, up, roles)
    except (CaptureError, ConfigError):
        raise
    except MemoryError:
        raise CaptureError(path, "is too large to read as a BVH file in memory") from None
    except (ValueError, TypeError, IndexError, KeyError, OverflowError, ArithmeticError, RecursionError,
            np.linalg.LinAlgError) as e:  # anything a malformed file could still trigger
        msg = " ".join(str(e).split())[:160] or type(e).__name__
        raise CaptureError(path, f"is not a readable BVH file: {msg}") from None


def _read_bvh_text(path: Path, raw: bytes, scale: float | None, up: str,
                   roles: dict[str, str] | None) -> BvhMotion:
    text = raw.decode("utf-8", errors="replace")
    lines = _lines(text)

    motion_k, n, dt, first, frames_line = _find_motion_or_header_error(lines, path)
    h = _parse_hierarchy(lines[:motion_k], path, motion_k + 1)
    if h.n_channels == 0:
        raise CaptureError(path, f"line {h.joints[0].line}: the HIERARCHY declares no CHANNELS, "
                                 "so there is no motion to read")
    values = _parse_frames(lines, first, n, h.n_channels, path, frames_line)

    joints = h.joints
    moving = [j.name for j in joints[1:] if any(k == "pos" for k, _, _ in j.channels)]
    if moving:
        log.warning("%s: position channels of %d non-root joint(s) (%s) are ignored: the format "
                    "has fixed bone offsets, the OFFSET lines are used", path, len(moving),
                    ", ".join(moving[:5]) + (", ..." if len(moving) > 5 else ""))

    R_local = _local_rotations(joints, values)
    root_pos = _root_position(joints[0], values)
    up_axis = 1 if up == "y" else 2
    if scale is None:
        scale = choose_scale(_height_estimates(h, R_local, root_pos, up_axis), path)
        log.info("%s: %g m per file unit chosen automatically", path, scale)
    scale = float(scale)

    offsets = np.array([j.offset for j in joints]) * scale
    offsets[0] = 0.0
    root_pos = root_pos * scale
    if up == "y":
        C = Y_UP_TO_Z_UP
        offsets = offsets @ C.T
        root_pos = root_pos @ C.T
        R_local = C @ R_local @ C.T
    N, J = R_local.shape[:2]
    rotvec = Rotation.from_matrix(R_local.reshape(-1, 3, 3)).as_rotvec().reshape(N, J, 3)

    names = tuple(j.name for j in joints)
    parents = np.array([j.parent for j in joints], dtype=np.int64)
    body = BodyStream(t=np.arange(N) * dt, joint_names=names, parents=parents, offsets=offsets,
                      local_rotvec=rotvec, root_translation=root_pos)
    picked = find_roles(names, parents, path, roles)
    log.debug("read %s: %d joints, %d frames at %.4g s, scale %g m/unit, roles %s",
              path, J, N, dt, scale, picked)
    return BvhMotion(body=body, roles=picked, frame_time=dt, source=path, scale=scale)


def _joint_list(names: list[str]) -> str:
    shown = ", ".join(n[:40] for n in names[:30])
    return shown + (f", ... ({len(names)} joints)" if len(names) > 30 else "")


def _find_motion_or_header_error(lines: list[str], path: Path):
    """:func:`_find_motion`, but a file without MOTION first gets its HIERARCHY checked, so
    that a broken header is reported at its own line."""
    if not any(ln.strip().upper() == "MOTION" for ln in lines):
        h = _parse_hierarchy(lines, path, len(lines), trailing_ok=True)
        raise CaptureError(path, f"line {h.end_line + 1}: no MOTION block after the HIERARCHY "
                                 f"(which ends on line {h.end_line})")
    return _find_motion(lines, path)
