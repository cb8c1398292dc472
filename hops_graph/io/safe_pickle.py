"""A restricted pickle loader for recordings stored as pickles of numpy arrays (e.g. HPS).

:func:`load_pickle` reads a pickle with an unpickler whose ``find_class`` admits only the
globals that pickles of numpy arrays and builtin containers need (:data:`ALLOWED_GLOBALS`).
Any other global (``os.system``, ``builtins.eval``, ``subprocess.Popen``, a user class, ...)
is refused *before* it is called, with a :class:`~hops_graph.errors.CaptureError` naming the
file and the refused global, so loading an untrusted file never runs its code.
"""
from __future__ import annotations

import logging
import pickle
from pathlib import Path
from typing import Any

from ..errors import CaptureError

log = logging.getLogger(__name__)

#: (module, name) pairs the loader resolves. numpy 1.x pickles name ``numpy.core``, numpy 2.x
#: ``numpy._core``; ``_frombuffer`` is what protocol-5 pickles of arrays use;
#: ``_codecs.encode`` is what Python 2 era pickles use for byte strings (it only encodes text).
ALLOWED_GLOBALS: frozenset[tuple[str, str]] = frozenset({
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy.core.multiarray", "scalar"),
    ("numpy._core.multiarray", "scalar"),
    ("numpy.core.numeric", "_frombuffer"),
    ("numpy._core.numeric", "_frombuffer"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
    ("collections", "OrderedDict"),
    ("_codecs", "encode"),
    *(("builtins", n) for n in ("dict", "list", "tuple", "set", "frozenset", "int", "float",
                                "complex", "bool", "str", "bytes", "bytearray")),
    *(("__builtin__", n) for n in ("dict", "list", "tuple", "set", "frozenset", "int", "float",
                                   "complex", "bool", "str", "bytes", "bytearray")),
})


class _Refused(Exception):
    """Raised inside the unpickler for a global that is not allowed."""

    def __init__(self, module: str, name: str):
        super().__init__(f"{module}.{name}")
        self.module = module
        self.name = name


class RestrictedUnpickler(pickle.Unpickler):
    """An unpickler that resolves only :data:`ALLOWED_GLOBALS`."""

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in ALLOWED_GLOBALS:
            if module == "__builtin__":
                module = "builtins"
            return super().find_class(module, name)
        raise _Refused(module, name)


def load_pickle(path: str | Path) -> Any:
    """Load a pickle that may hold only numpy arrays, numpy scalars/dtypes and builtin containers.

    Python 2 pickles (text stored as byte strings) are retried with ``encoding="latin1"``, as
    numpy recommends. Raises :class:`CaptureError` naming the file for a missing or unreadable
    file and for a refused global (naming it, e.g. ``'os.system'``); nothing refused is ever called.
    """
    path = Path(path)
    if not path.is_file():
        raise CaptureError(path, "no such pickle file" if not path.exists() else "is not a file")
    for encoding in ("ASCII", "latin1"):
        try:
            with open(path, "rb") as f:
                return RestrictedUnpickler(f, encoding=encoding).load()
        except _Refused as e:
            log.debug("%s: refused global %s.%s", path, e.module, e.name)
            raise CaptureError(path, f"refuses to load '{e.module}.{e.name}': only numpy arrays "
                                     "and builtin containers are allowed") from None
        except UnicodeDecodeError:
            if encoding == "latin1":
                raise CaptureError(path, "is a pickle whose text is neither ASCII nor latin-1") from None
            continue
        except CaptureError:
            raise
        except Exception as e:  # truncated files, not a pickle, bad opcodes, failed numpy rebuilds
            raise CaptureError(path, f"is not a readable pickle: {type(e).__name__}: {e}") from None
    raise AssertionError("unreachable")
