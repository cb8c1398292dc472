"""AMASS reader (:func:`read_amass`): an ``.npz`` of SMPL, SMPL-H or SMPL-X poses."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from .. import limits
from ..core.safe_io import load_npz
from .import_common import _fail, _frame_times, _require_file, _robust, _show
from .smpl import SmplMotion, _smpl_arrays

_NPZ_KEYS = ("poses", "trans", "mocap_framerate", "mocap_frame_rate", "betas")


def _read_npz(path: Path, keys: Sequence[str]) -> dict[str, np.ndarray]:
    """The members ``keys`` (those present) of an ``.npz`` archive, each checked from its zip and
    ``.npy`` headers before it is decompressed (:func:`hops_graph.core.safe_io.load_npz`)."""
    return load_npz(path, keys)


@_robust("AMASS .npz")
def read_amass(path: str | Path, rate_hz: float | None = None) -> SmplMotion:
    """AMASS ``.npz``: ``poses`` (N,72) SMPL, or (N,66) / (N,156) SMPL-H / (N,165) SMPL-X whose
    first 22 joints are SMPL's (the two SMPL hand joints are then zero), ``trans`` (N,3) m,
    ``mocap_framerate`` (or ``mocap_frame_rate``) Hz unless ``rate_hz`` is given; ``betas`` kept."""
    path = Path(path)
    _require_file(path, "AMASS .npz")
    if rate_hz is not None:
        rate_hz = limits.check_rate(rate_hz, "--rate-hz")
    data = _read_npz(path, _NPZ_KEYS)
    for k in ("poses", "trans"):
        if k not in data:
            _fail(path, "required key is missing", key=k)
    p, tr = _smpl_arrays(path, data["poses"], data["trans"], "poses", "trans", allow_body_only=True)
    if rate_hz is None:
        key = "mocap_framerate" if "mocap_framerate" in data else "mocap_frame_rate"
        if key not in data:
            _fail(path, "required key is missing (or give the rate with --rate-hz)", key="mocap_framerate")
        r = np.asarray(data[key])
        if r.size != 1 or r.dtype.kind not in "fiu" or not np.isfinite(r).all():
            _fail(path, f"must be one frame rate in Hz, got {_show(r if r.size != 1 else r.reshape(-1)[0])}", key=key)
        rate_hz = float(r.reshape(-1)[0])
        if not limits.MIN_RATE_HZ <= rate_hz <= limits.MAX_RATE_HZ:
            _fail(path, f"frame rate {rate_hz:g} Hz is outside {limits.MIN_RATE_HZ:g} to {limits.MAX_RATE_HZ:g} Hz",
                  key=key)
    betas = data.get("betas")
    betas = np.asarray(betas, np.float64).reshape(-1) if betas is not None and betas.dtype.kind in "fiu" else None
    if betas is not None and not np.isfinite(betas).all():
        betas = None
    return SmplMotion(_frame_times(path, p.shape[0], rate_hz, "poses"), p, tr, betas)
