"""Which BVH joints play the format's roles (``root``, ``head``, ``left_hand``, ``right_hand``), by name."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..core.capture import ROLES
from ..errors import CaptureError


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



def _joint_list(names: list[str]) -> str:
    shown = ", ".join(n[:40] for n in names[:30])
    return shown + (f", ... ({len(names)} joints)" if len(names) > 30 else "")

