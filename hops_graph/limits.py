"""Every size, range and rate the project accepts, in one place, each with its unit.

Inputs are checked against these numbers *before* anything is allocated, so that a small
malicious or broken file (a decompression bomb, a pickle of shared nested lists, a rate of
1e12 Hz, a duration of 1e7 s) becomes one :class:`~hops_graph.errors.HopsError` naming the file,
the key and the limit, within seconds, instead of filling the machine's memory.

The values are generous for real recordings (hours of 100 Hz IMU data, scenes of tens of
millions of points) and far below what would exhaust a 24 GiB machine. They are part of the
documented format (docs/format.md, "Limits").
"""
from __future__ import annotations

# --- sizes -----------------------------------------------------------------------------------
#: Largest number of elements in one array read from any file (npz member, CSV, pickle, JSON).
#: 2e8 float64 values are 1.6 GB.
MAX_ARRAY_ELEMENTS = 200_000_000
#: Largest size of one decompressed stream (gzip CSV, npz member), bytes.
MAX_DECOMPRESSED_BYTES = 4 * 1024**3
#: Largest decompressed/compressed ratio accepted once a stream is past
#: :data:`BOMB_RATIO_FROM_BYTES` (real gzip CSVs and npz members compress 2-20x).
MAX_COMPRESSION_RATIO = 200
BOMB_RATIO_FROM_BYTES = 64 * 1024**2
#: Largest text file parsed as JSON, bytes.
MAX_JSON_BYTES = 512 * 1024**2
#: Deepest nesting of lists/dicts accepted in JSON and unpickled data.
MAX_NESTING_DEPTH = 32
#: Largest number of joints in a BVH hierarchy, and the deepest joint chain.
MAX_BVH_JOINTS = 1000
MAX_BVH_DEPTH = 128

# --- physical ranges -------------------------------------------------------------------------
#: Largest absolute coordinate of any position (body root, camera, object, scene point), m.
MAX_POSITION_M = 10_000.0
#: Largest absolute time stamp, s (UNIX time stamps of TUM/Aria files, ~1.7e9 s, fit).
MAX_ABS_TIME_S = 1e10
#: Smallest step between two consecutive frame times, s (the rate limit below is on the median).
MIN_TIME_STEP_S = 1e-6
#: Sensor and body rates accepted, Hz (median over the stream).
MIN_RATE_HZ = 1.0
MAX_RATE_HZ = 10_000.0
#: Longest capture or simulated duration, s (24 h; the simulator has its own, smaller cap).
MAX_DURATION_S = 86_400.0
#: Longest simulated scenario, s.
MAX_SIM_DURATION_S = 3_600.0
#: Most body frames in one capture (24 h at 100 Hz is 8.64e6).
MAX_FRAMES = 10_000_000
#: Longest object or capture name, characters (file names are at most 255 bytes and ours get
#: prefixes such as ``object_<name>.tum`` and ``.<name>.writing-<tag>``).
MAX_NAME_CHARS = 100


def check_rate(rate_hz, what: str) -> float:
    """``rate_hz`` as a float inside [:data:`MIN_RATE_HZ`, :data:`MAX_RATE_HZ`], else ConfigError."""
    from .errors import ConfigError

    try:
        r = float(rate_hz)
    except (TypeError, ValueError):
        raise ConfigError(f"{what}: rate must be a number in Hz, got {rate_hz!r}") from None
    if not (MIN_RATE_HZ <= r <= MAX_RATE_HZ):
        raise ConfigError(f"{what}: rate {r:g} Hz is outside {MIN_RATE_HZ:g} to {MAX_RATE_HZ:g} Hz")
    return r


def check_elements(n: int, file, key: str | None = None) -> None:
    """Refuse an array of more than :data:`MAX_ARRAY_ELEMENTS` elements before allocating it."""
    if n > MAX_ARRAY_ELEMENTS:
        from .errors import CaptureError

        raise CaptureError(file, f"{n:.3g} elements, more than the limit of {MAX_ARRAY_ELEMENTS:.3g} "
                                 "(hops_graph.limits.MAX_ARRAY_ELEMENTS)", key=key)
