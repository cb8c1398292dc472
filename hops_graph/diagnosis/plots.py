"""The diagnosis' figures (matplotlib, Agg): per judged group (a family, or camera rotation and
translation apart), the whitened residual components' histogram against the unit normal density,
their QQ plot against the unit normal, and their norm per factor over body time with the contact
intervals shaded. Three PNGs, one panel per group."""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from .residuals import FamilyResiduals

log = logging.getLogger(__name__)

FILES = ("residual_histograms.png", "residual_qq.png", "residual_time.png")
HIST_RANGE = 6.0  # +- sigmas shown in the histograms (components beyond are clipped to the edge)


def plot_groups(fams: dict[str, FamilyResiduals]) -> list[tuple[str, FamilyResiduals, list[int] | None]]:
    """The panels: camera rotation and translation apart, every other family whole."""
    out = []
    for name, fr in fams.items():
        if name == "camera" and fr.w.shape[1] == 6:
            out += [("camera rotation", fr, [0, 1, 2]), ("camera translation", fr, [3, 4, 5])]
        else:
            out.append((name, fr, None))
    return out


def _grid(n: int):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = 4
    rows = max(1, int(np.ceil(n / cols)))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    return plt, fig, axes.ravel()


def _components(fr: FamilyResiduals, axes: list[int] | None) -> np.ndarray:
    W = fr.w if axes is None else fr.w[:, axes]
    return W[np.isfinite(W)]


def histograms(groups, path: Path) -> None:
    plt, fig, axs = _grid(len(groups))
    xs = np.linspace(-HIST_RANGE, HIST_RANGE, 200)
    for ax, (name, fr, axes) in zip(axs, groups):
        c = np.clip(_components(fr, axes), -HIST_RANGE, HIST_RANGE)
        ax.hist(c, bins=48, range=(-HIST_RANGE, HIST_RANGE), density=True, color="tab:blue", alpha=0.7)
        ax.plot(xs, np.exp(-0.5 * xs ** 2) / np.sqrt(2 * np.pi), "k-", lw=1, label="N(0,1)")
        ax.set_title(f"{name} (n={len(c)})", fontsize=9)
        ax.set_xlabel("whitened residual (sigmas)", fontsize=8)
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def qq(groups, path: Path) -> None:
    from scipy.stats import norm

    plt, fig, axs = _grid(len(groups))
    for ax, (name, fr, axes) in zip(axs, groups):
        c = np.sort(_components(fr, axes))
        if len(c):
            q = norm.ppf((np.arange(len(c)) + 0.5) / len(c))
            ax.plot(q, c, ".", ms=2)
            lim = max(3.0, float(np.abs(q).max()))
            ax.plot([-lim, lim], [-lim, lim], "k-", lw=0.8)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("unit normal quantile", fontsize=8)
        ax.set_ylabel("whitened residual", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def time_series(groups, contacts, path: Path) -> None:
    plt, fig, axs = _grid(len(groups))
    times = np.concatenate([fr.times for _, fr, _ in groups]) if groups else np.zeros(1)
    lo, hi = float(times.min()), float(max(times.max(), times.min() + 1e-3))
    for ax, (name, fr, axes) in zip(axs, groups):
        ax.set_xlim(lo, hi)
        W = fr.w if axes is None else fr.w[:, axes]
        norm_i = np.sqrt(np.nansum(W ** 2, axis=1) / np.maximum(np.isfinite(W).sum(axis=1), 1))
        for c in contacts:
            ax.axvspan(c.start, c.end, color="tab:orange", alpha=0.2, lw=0)
        ax.plot(fr.times, norm_i, ".", ms=2)
        ax.axhline(1.0, color="k", lw=0.6)
        ax.axhline(3.0, color="r", lw=0.6, ls="--")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("body time (s); contacts shaded", fontsize=8)
        ax.set_ylabel("rms whitened residual", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def write_plots(fams: dict[str, FamilyResiduals], contacts, folder: Path) -> list[str]:
    """The three PNGs in ``folder``; their names."""
    groups = plot_groups(fams)
    histograms(groups, folder / FILES[0])
    qq(groups, folder / FILES[1])
    time_series(groups, contacts, folder / FILES[2])
    log.info("diagnose: wrote %s", ", ".join(FILES))
    return list(FILES)
