"""Cross-check of the authors'-mode flex tape against an independent PyTorch implementation of the
same description (notes/method.md: segments of fixed length, curvature differences as variables,
tape anchored at the world origin, mean distance to the control points + lambda * mean |curvature
change|, torch.optim.Adam lr 1e-4 for 1000 steps, float64). Skips where torch is not installed
(it is not a dependency of the project); the numpy port must agree to within 1 mm."""
import numpy as np
import pytest

from hops_graph.reference.bending import bend_trajectory

torch = pytest.importorskip("torch")


def torch_tape(points, control, lam=1e3, lr=1e-4, iterations=1000):
    P = torch.tensor(points, dtype=torch.float64)
    full = torch.cat([torch.zeros(1, 2, dtype=torch.float64), P])
    seg = full[1:] - full[:-1]
    L = torch.linalg.vector_norm(seg, dim=1)
    heading = torch.atan2(seg[:, 1], seg[:, 0])
    k0 = torch.diff(heading, prepend=torch.zeros(1, dtype=torch.float64))
    k = k0.clone().requires_grad_(True)
    rows = np.flatnonzero(np.isfinite(control[:, 0]))
    idx = torch.tensor(rows)
    tgt = torch.tensor(control[rows], dtype=torch.float64)
    opt = torch.optim.Adam([k], lr=lr)

    def positions(kk):
        a = torch.cumsum(kk, 0)
        return torch.cumsum(L[:, None] * torch.stack([torch.cos(a), torch.sin(a)], 1), 0)

    for _ in range(iterations):
        opt.zero_grad()
        loss = torch.linalg.vector_norm(positions(k)[idx] - tgt, dim=1).mean() + lam * (k - k0).abs().mean()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return positions(k).numpy()


def _walk(n, seed):
    rng = np.random.default_rng(seed)
    heading = np.cumsum(rng.normal(scale=0.02, size=n))
    step = 1.1 / 60.0
    return np.column_stack([np.cos(heading), np.sin(heading)]).cumsum(axis=0) * step + [2.0, 1.0]


@pytest.mark.parametrize("case", ["straight", "curved-sparse", "curved-dense"])
def test_numpy_port_matches_torch_adam(case):
    torch.set_num_threads(1)
    if case == "straight":
        pts = np.column_stack([np.linspace(0.0, 4.0, 100), np.zeros(100)])
        ctrl = np.full_like(pts, np.nan)
        ctrl[75] = pts[75] + [0.0, 0.4]
    else:
        pts = _walk(1200, seed=1)
        rng = np.random.default_rng(2)
        ctrl = np.full_like(pts, np.nan)
        every = 200 if case == "curved-sparse" else 4
        rows = np.arange(10, len(pts), every)
        ctrl[rows] = pts[rows] + rng.normal(scale=0.05, size=(len(rows), 2)) + [0.2, -0.1]
    ours = bend_trajectory(pts, ctrl, mode="authors", lam=1e3, lr=1e-4, iterations=1000)
    ref = torch_tape(pts, ctrl)
    assert np.abs(ours - ref).max() < 1e-3
