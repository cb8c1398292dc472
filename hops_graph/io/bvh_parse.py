"""BVH parsing: the ``HIERARCHY`` block as joints, the ``MOTION`` block as an array of channel values.

Used by :func:`hops_graph.io.bvh.read_bvh` (which converts them to the format's body stream).
The hierarchy is read iteratively (a stack of open joints, not the call stack), at most
:data:`MAX_BVH_JOINTS` joints :data:`MAX_BVH_DEPTH` deep; every fault raises
:class:`~hops_graph.errors.CaptureError` naming the file and the line.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import limits
from ..errors import CaptureError

_CHANNELS = {"xposition": ("pos", 0), "yposition": ("pos", 1), "zposition": ("pos", 2),
             "xrotation": ("rot", 0), "yrotation": ("rot", 1), "zrotation": ("rot", 2)}
#: Limits of the HIERARCHY (hops_graph.limits): joints, and the deepest chain of nested joints.
MAX_BVH_JOINTS = limits.MAX_BVH_JOINTS
MAX_BVH_DEPTH = limits.MAX_BVH_DEPTH
_TOKEN = re.compile(r"[{}]|[^\s{}]+")


@dataclass
class BvhJoint:
    """One ROOT or JOINT entry: its name, parent index (-1 for the root), 1-based line, OFFSET
    (file units) and channels."""

    name: str
    parent: int
    line: int
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # (kind, axis, column) per channel, in the listed order
    channels: list[tuple[str, int, int]] = field(default_factory=list)


class BvhHierarchy:
    """The parsed ``HIERARCHY`` block."""

    def __init__(self):
        self.joints: list[BvhJoint] = []
        self.end_sites: list[tuple[int, np.ndarray]] = []  # (parent joint, offset)
        self.n_channels = 0
        self.end_line = 0  # 1-based line of the ROOT block's closing brace


def split_lines(text: str) -> list[str]:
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


def parse_hierarchy(lines: list[str], path: Path, end_line: int,
                     trailing_ok: bool = False) -> BvhHierarchy:
    toks = _Tokens(lines, path, end_line)
    h = BvhHierarchy()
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


def _parse_joints(toks: _Tokens, h: BvhHierarchy, root_line: int) -> None:
    """The ROOT block and every JOINT in it, iteratively: at most :data:`MAX_BVH_JOINTS` joints
    nested at most :data:`MAX_BVH_DEPTH` deep (a file of 5000 nested joints is refused at the
    line of the first joint beyond the limit)."""
    names: set[str] = set()
    stack: list[_Open] = []
    _open_joint(toks, h, stack, names, -1, root_line)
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
            _parse_channels(toks, h, joint, tline)
        elif word == "JOINT":
            _open_joint(toks, h, stack, names, cur.index, tline)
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


def _open_joint(toks: _Tokens, h: BvhHierarchy, stack: list[_Open], names: set[str], parent: int,
                line: int) -> None:
    """A new joint (its name is the rest of ``line``) under ``parent``, pushed on ``stack``."""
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
    h.joints.append(BvhJoint(name, parent, line))
    toks.expect("{")


def _parse_channels(toks: _Tokens, h: BvhHierarchy, joint: BvhJoint, tline: int) -> None:
    """The rest of a ``CHANNELS <count> <names...>`` line (on line ``tline``) into ``joint.channels``."""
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


def _find_motion(lines: list[str], path: Path) -> tuple[int, int, float, int, int]:
    """Locate MOTION; returns (motion line index, Frames, Frame Time, index of the first frame
    line, 1-based line of ``Frames:``)."""
    motion = next((k for k, ln in enumerate(lines) if ln.strip().upper() == "MOTION"), None)
    if motion is None:
        raise CaptureError(path, f"line {len(lines)}: no MOTION block (the file ends after the "
                                 "HIERARCHY)")
    k = _next_nonblank(lines, motion + 1, "'Frames:'", path)
    n = _frames_count(lines, k, path)
    frames_line = k + 1
    k = _next_nonblank(lines, k + 1, "'Frame Time:'", path)
    dt = _frame_time(lines, k, n, path)
    return motion, n, dt, k + 1, frames_line


def _next_nonblank(lines: list[str], k: int, what: str, path: Path) -> int:
    while k < len(lines) and not lines[k].strip():
        k += 1
    if k >= len(lines):
        raise CaptureError(path, f"line {len(lines)}: file ends before {what}")
    return k


def _header_value(lines: list[str], k: int, pattern: str, expected: str, path: Path) -> str:
    """The value on the ``Frames:`` or ``Frame Time:`` line ``lines[k]`` (``pattern``'s group)."""
    m = re.match(pattern, lines[k], re.IGNORECASE)
    if m is None:
        raise CaptureError(path, f"line {k + 1}: expected '{expected}', got "
                                 f"'{lines[k].strip()[:60]}'")
    return m.group(1)


def _frames_count(lines: list[str], k: int, path: Path) -> int:
    """``Frames: <count>`` on ``lines[k]``: 1 to MAX_FRAMES."""
    value = _header_value(lines, k, r"\s*frames\s*:\s*(\S*)\s*$", "Frames: <count>", path)
    try:
        if len(value) > 30:
            raise ValueError
        n = int(value)
    except ValueError:
        raise CaptureError(path, f"line {k + 1}: Frames must be an integer, got "
                                 f"'{value[:40]}'") from None
    if n <= 0:
        raise CaptureError(path, f"line {k + 1}: Frames must be at least 1, got {n}")
    if n > limits.MAX_FRAMES:
        raise CaptureError(path, f"line {k + 1}: Frames: {n} is more than the limit of {limits.MAX_FRAMES} "
                                 "(hops_graph.limits.MAX_FRAMES)")
    return n


def _frame_time(lines: list[str], k: int, n: int, path: Path) -> float:
    """``Frame Time: <seconds>`` on ``lines[k]``: a rate within the limits, ``n`` frames within MAX_DURATION_S."""
    value = _header_value(lines, k, r"\s*frame\s+time\s*:\s*(\S*)\s*$", "Frame Time: <seconds>", path)
    try:
        dt = float(value)
    except ValueError:
        raise CaptureError(path, f"line {k + 1}: Frame Time must be a number, got "
                                 f"'{value[:40]}'") from None
    if not np.isfinite(dt) or dt <= 0:
        raise CaptureError(path, f"line {k + 1}: Frame Time must be a positive number of "
                                 f"seconds, got {value[:40]}")
    if not limits.MIN_RATE_HZ <= 1.0 / dt <= limits.MAX_RATE_HZ:
        raise CaptureError(path, f"line {k + 1}: Frame Time {dt:g} s is a rate of {1.0 / dt:g} Hz, outside "
                                 f"{limits.MIN_RATE_HZ:g} to {limits.MAX_RATE_HZ:g} Hz")
    if n * dt > limits.MAX_DURATION_S:
        raise CaptureError(path, f"line {k + 1}: {n} frames of {dt:g} s last {n * dt:.6g} s, more than the "
                                 f"limit of {limits.MAX_DURATION_S:g} s (hops_graph.limits.MAX_DURATION_S)")
    return dt


def parse_frames(lines: list[str], start: int, n: int, n_channels: int, path: Path,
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



def locate_motion(lines: list[str], path: Path):
    """:func:`_find_motion`, but a file without MOTION first gets its HIERARCHY checked, so
    that a broken header is reported at its own line."""
    if not any(ln.strip().upper() == "MOTION" for ln in lines):
        h = parse_hierarchy(lines, path, len(lines), trailing_ok=True)
        raise CaptureError(path, f"line {h.end_line + 1}: no MOTION block after the HIERARCHY "
                                 f"(which ends on line {h.end_line})")
    return _find_motion(lines, path)
