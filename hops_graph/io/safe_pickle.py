"""A restricted, bounded pickle loader for recordings stored as pickles of numpy arrays (e.g. HPS).

:func:`load_pickle` reads a pickle with an unpickler whose ``find_class`` admits only the
globals that pickles of numpy arrays and builtin containers need (:data:`ALLOWED_GLOBALS`).
Any other global (``os.system``, ``builtins.eval``, ``subprocess.Popen``, a user class, ...)
is refused *before* it is called, with a :class:`~hops_graph.errors.CaptureError` naming the
file and the refused global, so loading an untrusted file never runs its code.

The loader also bounds what a small file can make the process allocate or do
(:mod:`hops_graph.limits`), each checked before the allocation:

- the file is at most :data:`MAX_PICKLE_BYTES`;
- before anything is unpickled, a scan of the opcodes refuses containers nested deeper than
  :data:`~hops_graph.limits.MAX_NESTING_DEPTH` (a 1 MB pickle of a tuple nested 10^6 deep
  otherwise crashes the interpreter when it is hashed);
- the admitted callables that allocate from a number in the file (``bytes(n)``,
  ``bytearray(n)``, numpy's ``_reconstruct`` and ``ndarray(shape)``) refuse more than
  :data:`~hops_graph.limits.MAX_ARRAY_ELEMENTS`; ``_codecs.encode`` admits only latin-1;
- after loading, :func:`check_structure` counts the elements the data would expand to
  (shared sub-lists counted as expanded, without expanding them) and refuses more than
  :data:`~hops_graph.limits.MAX_ARRAY_ELEMENTS`, cycles and too deep nesting, so that
  ``np.asarray`` of the result cannot explode (a 2 KB pickle of a list nested 25 deep and 10
  wide through the pickle memo is 10^25 numbers).
"""
from __future__ import annotations

import io
import logging
import math
import pickle
import pickletools
from pathlib import Path
from typing import Any

import numpy as np

from .. import limits
from ..errors import CaptureError

log = logging.getLogger(__name__)

#: Largest pickle file read, bytes (a 24 h HPS recording at 30 Hz is about 1.6 GB).
MAX_PICKLE_BYTES = 2 * 1024**3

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


class _Limit(Exception):
    """Raised inside the unpickler (or the scans) for data beyond a limit; the message says which."""


def _too_many(n: int, what: str) -> _Limit:
    return _Limit(f"{what} of {n:.3g} elements, more than the limit of {limits.MAX_ARRAY_ELEMENTS:.3g} "
                  "(hops_graph.limits.MAX_ARRAY_ELEMENTS)")


def _n_elements(shape: Any) -> int:
    dims = shape if isinstance(shape, (tuple, list)) else (shape,)
    try:
        dims = [int(d) for d in dims]
    except (TypeError, ValueError):
        raise _Limit(f"an array shape that is not a tuple of integers") from None
    if any(d < 0 for d in dims):
        raise _Limit("an array shape with a negative size")
    return math.prod(dims)


def _guard_size(n: int, what: str) -> None:
    if n > limits.MAX_ARRAY_ELEMENTS:
        raise _too_many(n, what)


def _guarded(module: str, name: str, real: Any) -> Any:
    """``real``, or a wrapper checking the sizes it would allocate from numbers in the file."""
    if name in ("bytes", "bytearray"):
        def make(*args):
            if args and isinstance(args[0], int) and not isinstance(args[0], bool):
                _guard_size(args[0], f"{name}({args[0]})")
            return real(*args)
        return make
    if name == "encode":
        def encode(obj, encoding="utf-8", errors="strict"):
            if str(encoding).lower().replace("_", "-") not in ("latin1", "latin-1", "iso-8859-1"):
                raise _Refused(module, f"{name} with encoding {encoding!r}")
            return real(obj, encoding, errors)
        return encode
    if name == "_reconstruct":
        def reconstruct(subtype, shape, dtype):
            if subtype is _GuardedNdarray:
                subtype = np.ndarray
            _guard_size(_n_elements(shape), "an array")
            return real(subtype, shape, dtype)
        return reconstruct
    if name == "ndarray":
        return _GuardedNdarray
    return real


class _GuardedNdarray:
    """Stands for ``numpy.ndarray`` in a pickle: checks the shape before numpy allocates it."""

    def __new__(cls, shape, *args, **kwargs):
        _guard_size(_n_elements(shape), "an array")
        return np.ndarray(shape, *args, **kwargs)


class RestrictedUnpickler(pickle.Unpickler):
    """An unpickler that resolves only :data:`ALLOWED_GLOBALS` (size-checked, see the module)."""

    def find_class(self, module: str, name: str) -> Any:
        if (module, name) in ALLOWED_GLOBALS:
            if module == "__builtin__":
                module = "builtins"
            return _guarded(module, name, super().find_class(module, name))
        raise _Refused(module, name)


# ----------------------------------------------------------------------------- opcode scan
_PUSH_SCALAR = {"INT", "BININT", "BININT1", "BININT2", "LONG", "LONG1", "LONG4", "STRING", "BINSTRING",
                "SHORT_BINSTRING", "BINBYTES", "SHORT_BINBYTES", "BINBYTES8", "BYTEARRAY8", "UNICODE",
                "SHORT_BINUNICODE", "BINUNICODE", "BINUNICODE8", "FLOAT", "BINFLOAT", "NONE", "NEWTRUE",
                "NEWFALSE", "GLOBAL", "PERSID", "EXT1", "EXT2", "EXT4", "NEXT_BUFFER"}
_EMPTY = {"EMPTY_LIST", "EMPTY_DICT", "EMPTY_SET", "EMPTY_TUPLE"}
_FROM_MARK = {"TUPLE", "LIST", "DICT", "FROZENSET", "OBJ", "INST"}
_INTO_TOP_FROM_MARK = {"APPENDS", "SETITEMS", "ADDITEMS"}


def scan_nesting(data: bytes) -> None:
    """Refuse (``_Limit``) a pickle whose containers nest deeper than MAX_NESTING_DEPTH, from its
    opcodes alone (nothing is built). Each stack entry is a one-item list holding its depth, shared
    with the memo, so a memoized container that grows later is seen grown; malformed opcode streams
    raise ValueError/KeyError/IndexError (reported as unreadable by :func:`load_pickle`)."""
    scan = _NestingScan(limits.MAX_NESTING_DEPTH)
    for op, arg, _ in pickletools.genops(data):
        if not scan.container_op(op.name):
            scan.stack_op(op.name, arg)


class _NestingScan:
    """The state of :func:`scan_nesting`: the depths on the pickle machine's stack, its marks and memo."""

    def __init__(self, max_depth: int):
        self.max_depth = max_depth
        self.stack: list[list[int]] = []
        self.marks: list[int] = []
        self.memo: dict[int, list[int]] = {}

    def push(self, depth: int) -> None:
        if depth > self.max_depth:
            raise _Limit(f"data nested deeper than {self.max_depth} levels (hops_graph.limits.MAX_NESTING_DEPTH)")
        self.stack.append([depth])

    def pop_mark(self) -> list[list[int]]:
        k = self.marks.pop()
        items = self.stack[k:]
        del self.stack[k:]
        return items

    def grow(self, node: list[int], items) -> None:
        d = max((i[0] for i in items), default=0) + 1
        if d > node[0]:
            if d > self.max_depth:
                raise _Limit(f"data nested deeper than {self.max_depth} levels "
                             "(hops_graph.limits.MAX_NESTING_DEPTH)")
            node[0] = d

    def container_op(self, name: str) -> bool:
        """Track an opcode that pushes a value or fills a container; False for any other."""
        stack = self.stack
        if name in _PUSH_SCALAR:
            self.push(0)
        elif name in _EMPTY:
            self.push(1)
        elif name in _FROM_MARK:
            items = self.pop_mark()
            self.push(max((i[0] for i in items), default=0) + 1)
        elif name in ("TUPLE1", "TUPLE2", "TUPLE3"):
            n = int(name[-1])
            if len(stack) < n:
                raise ValueError(f"{name} on a stack of {len(stack)} items")
            items = stack[-n:]
            del stack[-n:]
            self.push(max(i[0] for i in items) + 1)
        elif name == "APPEND":
            item = stack.pop()
            self.grow(stack[-1], [item])
        elif name == "SETITEM":
            v, k = stack.pop(), stack.pop()
            self.grow(stack[-1], [k, v])
        elif name in _INTO_TOP_FROM_MARK:
            items = self.pop_mark()
            self.grow(stack[-1], items)
        elif name == "BUILD":
            state = stack.pop()
            self.grow(stack[-1], [state])
        elif name in ("REDUCE", "NEWOBJ"):
            args, _f = stack.pop(), stack.pop()
            self.push(args[0])
        elif name == "NEWOBJ_EX":
            kw, args, _c = stack.pop(), stack.pop(), stack.pop()
            self.push(max(kw[0], args[0]))
        elif name == "STACK_GLOBAL":
            stack.pop()
            stack.pop()
            self.push(0)
        elif name == "BINPERSID":
            stack.pop()
            self.push(0)
        else:
            return False
        return True

    def stack_op(self, name: str, arg) -> None:
        """Track a mark, pop, dup or memo opcode (PROTO, FRAME, STOP, READONLY_BUFFER: nothing)."""
        stack = self.stack
        if name == "MARK":
            self.marks.append(len(stack))
        elif name == "POP":
            if self.marks and self.marks[-1] == len(stack):  # POP of a MARK
                self.marks.pop()
            else:
                stack.pop()
        elif name == "POP_MARK":
            self.pop_mark()
        elif name == "DUP":
            stack.append(stack[-1])
        elif name in ("PUT", "BINPUT", "LONG_BINPUT"):
            self.memo[arg] = stack[-1]
        elif name == "MEMOIZE":
            self.memo[len(self.memo)] = stack[-1]
        elif name in ("GET", "BINGET", "LONG_BINGET"):
            stack.append(self.memo[arg])


# ----------------------------------------------------------------------------- structure check
_CONTAINERS = (list, tuple, dict, set, frozenset)


def _children(o: Any):
    if isinstance(o, dict):
        for k, v in o.items():
            yield k
            yield v
    elif isinstance(o, np.ndarray):
        yield from o.flat
    else:
        yield from o


def _is_node(o: Any) -> bool:
    return isinstance(o, _CONTAINERS) or (isinstance(o, np.ndarray) and o.dtype == object)


def check_structure(obj: Any, file: str | Path, key: str | None = None) -> None:
    """Refuse data that would expand to more than MAX_ARRAY_ELEMENTS elements, nests deeper
    than MAX_NESTING_DEPTH or holds a cycle, without expanding it (shared sub-lists are counted
    once per reference, by a memo on their identity; the walk is iterative).

    A number, string or bytes counts 1, a numeric array its size, a container the sum of its
    items (a dict its keys and values). Raises :class:`CaptureError` naming ``file`` (and ``key``).
    """
    max_n, max_depth = limits.MAX_ARRAY_ELEMENTS, limits.MAX_NESTING_DEPTH
    memo: dict[int, tuple[int, int]] = {}
    on_path: set[int] = set()
    stack: list[tuple[Any, bool]] = [(obj, False)]

    def leaf(o: Any) -> int:
        return int(o.size) if isinstance(o, np.ndarray) else 1

    while stack:
        o, done = stack.pop()
        if not _is_node(o):
            continue
        i = id(o)
        if done:
            on_path.discard(i)
            n, depth = 0, 0
            for c in _children(o):
                if _is_node(c):
                    cn, cd = memo[id(c)]
                    n += cn
                    depth = max(depth, cd)
                else:
                    n += leaf(c)
            depth += 1
            if depth > max_depth:
                raise CaptureError(file, f"holds data nested deeper than {max_depth} levels "
                                         "(hops_graph.limits.MAX_NESTING_DEPTH)", key=key)
            if n > max_n:
                raise CaptureError(file, f"holds nested data that expands to at least {n:.3g} elements, more than the limit "
                                         f"of {max_n:.3g} (hops_graph.limits.MAX_ARRAY_ELEMENTS)", key=key)
            memo[i] = (n, depth)
            continue
        if i in memo:
            continue
        if i in on_path:
            raise CaptureError(file, "holds a list or dict that contains itself (a cycle)", key=key)
        if len(on_path) >= max_depth + 1:
            raise CaptureError(file, f"holds data nested deeper than {max_depth} levels "
                                     "(hops_graph.limits.MAX_NESTING_DEPTH)", key=key)
        on_path.add(i)
        stack.append((o, True))
        for c in _children(o):
            if _is_node(c) and id(c) not in memo:
                stack.append((c, False))


# ----------------------------------------------------------------------------- loading
def load_pickle(path: str | Path) -> Any:
    """Load a pickle that may hold only numpy arrays, numpy scalars/dtypes and builtin containers,
    within the limits of the module docstring.

    Python 2 pickles (text stored as byte strings) are retried with ``encoding="latin1"``, as
    numpy recommends. Raises :class:`CaptureError` naming the file for a missing or unreadable
    file, for a refused global (naming it, e.g. ``'os.system'``; nothing refused is ever called)
    and for data beyond a limit (naming the limit).
    """
    path = Path(path)
    if not path.is_file():
        raise CaptureError(path, "no such pickle file" if not path.exists() else "is not a file")
    try:
        size = path.stat().st_size
        if size > MAX_PICKLE_BYTES:
            raise CaptureError(path, f"is {size / 1024**3:.3g} GiB, more than the limit of "
                                     f"{MAX_PICKLE_BYTES / 1024**3:g} GiB for a pickle "
                                     "(hops_graph.io.safe_pickle.MAX_PICKLE_BYTES)")
        data = path.read_bytes()
    except OSError as e:
        raise CaptureError(path, f"cannot be read: {e.strerror or e}") from None
    try:
        scan_nesting(data)
    except _Limit as e:
        raise CaptureError(path, f"refused: {e}") from None
    except Exception as e:  # truncated files, not a pickle, bad opcodes
        raise CaptureError(path, f"is not a readable pickle: {_describe(e)}") from None
    for encoding in ("ASCII", "latin1"):
        try:
            obj = RestrictedUnpickler(io.BytesIO(data), encoding=encoding).load()
        except _Refused as e:
            log.debug("%s: refused global %s.%s", path, e.module, e.name)
            raise CaptureError(path, f"refuses to load '{e.module}.{e.name}': only numpy arrays "
                                     "and builtin containers are allowed") from None
        except _Limit as e:
            raise CaptureError(path, f"refused: {e}") from None
        except UnicodeDecodeError:
            if encoding == "latin1":
                raise CaptureError(path, "is a pickle whose text is neither ASCII nor latin-1") from None
            continue
        except CaptureError:
            raise
        except MemoryError:
            raise CaptureError(path, "is a pickle too large to load in memory") from None
        except Exception as e:  # truncated files, not a pickle, bad opcodes, failed numpy rebuilds
            raise CaptureError(path, f"is not a readable pickle: {_describe(e)}") from None
        if isinstance(obj, dict):  # name the key of a recording's dict of arrays
            for k, v in obj.items():
                check_structure(v, path, key=k if isinstance(k, str) else None)
        check_structure(obj, path)
        return obj
    raise AssertionError("unreachable")


def _describe(e: BaseException) -> str:
    """``Type: message`` on one line, at most 200 characters."""
    msg = " ".join(str(e).split())
    text = f"{type(e).__name__}: {msg}" if msg else type(e).__name__
    return text if len(text) <= 200 else text[:197] + "..."
