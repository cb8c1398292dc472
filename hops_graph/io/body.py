"""The body of an import (:func:`read_body_file`): a motion file of any body format, by extension."""
from __future__ import annotations

from pathlib import Path

from ..core.capture import BodyStream
from ..core.skeleton import DEFAULT_ROLES
from ..errors import ConfigError
from .amass import read_amass
from .bvh import read_bvh
from .hps import read_hps_motion
from .import_common import DEFAULT_HEIGHT_M, HPS_RATE_HZ, PICKLE_EXTENSIONS, _fail
from .ireplica import read_ireplica_motion
from .smpl import smpl_to_body


def read_body_file(path: str | Path, *, up: str | None = None, height_m: float = DEFAULT_HEIGHT_M,
                   rate_hz: float | None = None, scale: float | None = None,
                   roles: dict[str, str] | None = None) -> tuple[BodyStream, dict[str, str], str]:
    """A body motion from a ``.bvh``, AMASS ``.npz``, HPS pickle or iReplica motion ``.json``
    -> ``(body, roles, description)``. ``up`` defaults to the format's custom (BVH, HPS and
    iReplica y, AMASS z); ``rate_hz`` overrides the file's rate (HPS: default 30 Hz);
    ``scale`` is BVH metres per file unit (None: automatic); ``roles`` names BVH joints for
    roles (CLI ``--opt role.head=JOINT``)."""
    path = Path(path)
    ext = path.suffix.lower()
    if roles and ext != ".bvh":
        raise ConfigError(f"--opt role.{next(iter(roles))}: roles can be named for a BVH body only; "
                          f"{path.name} is put on the built-in SMPL skeleton")
    if ext == ".bvh":
        m = read_bvh(path, scale=scale, up=up or "y", roles=roles)
        b = m.body
        return b, dict(m.roles), f"BVH {path.name}: {b.n_frames} frames, {b.n_joints} joints, " \
                                 f"{1.0 / m.frame_time:.4g} Hz, scale {m.scale:.4g} m/unit"
    if ext == ".npz":
        motion, what, up = read_amass(path, rate_hz), "AMASS", up or "z"
    elif ext in PICKLE_EXTENSIONS:
        motion, what, up = read_hps_motion(path, rate_hz or HPS_RATE_HZ), "HPS", up or "y"
    elif ext == ".json":
        motion, what, up = read_ireplica_motion(path), "iReplica", up or "y"
    else:
        _fail(path, "is not a body motion file this importer reads (.bvh, AMASS .npz, HPS .pkl, "
                    "iReplica motion .json)")
    b = smpl_to_body(motion, up=up, height_m=height_m)
    span = b.t[-1] - b.t[0]
    return b, dict(DEFAULT_ROLES), (f"{what} SMPL {path.name}: {b.n_frames} frames over {span:.3g} s on "
                                    f"the built-in 24-joint skeleton ({height_m:g} m), {up}-up source")
