"""Import circles among the project's modules.

Every import of ``hops_graph/`` and ``factors/`` (top level, inside functions, under
``TYPE_CHECKING``) is an edge; a strongly connected component of more than one module is a
circle. A module importing its own package's ``__init__`` is not counted (a package's
``__init__`` here only re-exports lazily).

    python tools/import_cycles.py [ROOT]      prints the circles; exit 1 when there is one
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components


def modules(root: Path) -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (file, is a package's ``__init__``)."""
    out = {}
    for pkg in ("hops_graph", "factors"):
        for f in sorted((root / pkg).rglob("*.py")):
            parts = list(f.relative_to(root).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            out[".".join(parts[:-1] if is_pkg else parts)] = (f, is_pkg)
    return out


def import_edges(root: Path) -> dict[str, set[str]]:
    """Module -> the project's modules it imports."""
    mods = modules(root)

    def resolve(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    edges: dict[str, set[str]] = {m: set() for m in mods}
    for m, (f, is_pkg) in mods.items():
        base = m.split(".") if is_pkg else m.split(".")[:-1]
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                pre = base[:len(base) - node.level + 1] if node.level else []
                mod = ".".join(pre + ([node.module] if node.module else []))
                targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
            else:
                continue
            for t in targets:
                r = resolve(t)
                if r and r != m and not m.startswith(r + "."):
                    edges[m].add(r)
    return edges


def import_circles(root: str | Path = ".") -> list[list[str]]:
    """The circles (each a sorted list of modules), none when the import graph is acyclic."""
    edges = import_edges(Path(root))
    names = sorted(edges)
    idx = {n: i for i, n in enumerate(names)}
    rows = [idx[a] for a in names for _ in edges[a]]
    cols = [idx[b] for a in names for b in edges[a]]
    graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(names), len(names)))
    _, labels = connected_components(graph, directed=True, connection="strong")
    groups: dict[int, list[str]] = {}
    for n, lab in zip(names, labels):
        groups.setdefault(int(lab), []).append(n)
    return [sorted(g) for g in groups.values() if len(g) > 1]


def main(argv: list[str] | None = None) -> int:
    root = Path((argv or sys.argv[1:] or ["."])[0])
    circles = import_circles(root)
    edges = import_edges(root)
    print(f"{len(edges)} modules, {sum(map(len, edges.values()))} import edges")
    for c in circles:
        print("CIRCLE:", " <-> ".join(c))
    print("no import circle" if not circles else f"{len(circles)} circle(s)")
    return 1 if circles else 0


if __name__ == "__main__":
    sys.exit(main())
