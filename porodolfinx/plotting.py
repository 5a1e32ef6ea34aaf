"""PNG plots of 1D runs: space-time maps of xi and phi, momenta, D(t)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .io import atomic_path  # noqa: E402


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path


def plot_space_time(path: Path, x, t, xi, phi, title: str = "") -> Path:
    """Space-time maps of xi = X - x (solid) and phi = Y - x (fluid), as in the paper's figures."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True, constrained_layout=True)
    for ax, field, name in zip(axes, (xi, phi), (r"$\xi = X - x$ (solid)", r"$\phi = Y - x$ (fluid)")):
        vmax = float(np.abs(field).max()) or 1.0
        mesh = ax.pcolormesh(x, t, field, shading="auto", cmap="RdBu_r", vmin=-vmax, vmax=vmax)
        ax.set_xlabel("x")
        ax.set_title(name)
        fig.colorbar(mesh, ax=ax)
    axes[0].set_ylabel("t")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_momenta(path: Path, series: dict, title: str = "", reference: dict | None = None) -> Path:
    """M_s, M_f and M against t (`fluid_solid_momentum`); dashed: an optional reference run."""
    fig, ax = plt.subplots(figsize=(7.5, 4.2), constrained_layout=True)
    for key, color in (("M_s", "tab:blue"), ("M_f", "tab:red"), ("M", "black")):
        ax.plot(series["t"], series[key], color=color, label=key)
        if reference is not None:
            ax.plot(reference["t"], reference[key], color=color, ls="--", lw=1, label=f"{key} (reference)")
    ax.set_xlabel("t")
    ax.set_ylabel("momentum")
    ax.legend(ncol=2, fontsize=8)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def plot_D(path: Path, x, t, D, times_shown: int = 11, title: str = "") -> Path:
    """D = (1-g0) X + g0 Y - x versus x at several times and its mean versus t (`Lagr_var_connect`)."""
    fig, (ax_x, ax_t) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for i in np.linspace(0, len(t) - 1, min(times_shown, len(t))).astype(int):
        ax_x.plot(x, D[i], label=f"t = {t[i]:.3g}")
    ax_x.set_xlabel("x")
    ax_x.set_ylabel(r"$(1-g_0)X + g_0 Y - x$")
    ax_x.legend(fontsize=7, ncol=2)
    ax_t.plot(t, D.mean(axis=1), color="black")
    ax_t.set_xlabel("t")
    ax_t.set_ylabel("D(t)")
    if title:
        fig.suptitle(title)
    return _save(fig, path)
