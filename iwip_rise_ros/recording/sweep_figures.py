"""
PNG figures of parameter sweeps.

Heatmaps of 2-D grids, curves of 1-D grids, histograms and empirical CDFs of Monte Carlo
samples (matplotlib Agg, no pyplot state).
"""
from pathlib import Path

import numpy as np

from .figures import _canvas, STYLE


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    return path


def heatmap(path, x_name, x, y_name, y, value, label: str, fell=None,
            title: str = '') -> Path:
    """Heatmap of ``value`` (len(x) x len(y)) over a 2-D grid; fallen cells hatched grey."""
    import matplotlib
    with matplotlib.rc_context(STYLE):
        fig, (ax,) = _canvas(1, 1, 4.2)
        grid = np.array(value, dtype=float).reshape(len(x), len(y)).T
        if fell is not None:
            grid = np.where(np.array(fell).reshape(len(x), len(y)).T, np.nan, grid)
        mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(grid), shading='nearest',
                             cmap='viridis')
        ax.set_facecolor('0.75')
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_xlabel(x_name)
        ax.set_ylabel(y_name)
        ax.set_title(title or f'{label} (grey: fell)', fontsize=9)
        return _save(fig, path)


def curves(path, x_name, series: dict, label: str, title: str = '', logy=False) -> Path:
    """One line per entry of ``series`` (name -> (x, y)) against a swept parameter."""
    import matplotlib
    with matplotlib.rc_context(STYLE):
        fig, (ax,) = _canvas(1, 1, 3.6)
        for name, (x, y) in series.items():
            ax.plot(x, y, marker='.', label=name)
        if logy:
            ax.set_yscale('log')
        ax.set_xlabel(x_name)
        ax.set_ylabel(label)
        ax.set_title(title, fontsize=9)
        ax.legend()
        return _save(fig, path)


def histogram_ecdf(path, name: str, values, label: str) -> Path:
    """Histogram and empirical CDF of the finite ``values`` of one result column."""
    import matplotlib
    values = np.asarray(values, dtype=float)
    finite = np.sort(values[np.isfinite(values)])
    with matplotlib.rc_context(STYLE):
        fig, axes = _canvas(1, 2, 3.0)
        if finite.size:
            axes[0].hist(finite, bins=min(50, max(5, finite.size // 10)))
            axes[1].step(finite, np.arange(1, finite.size + 1) / values.size, where='post')
        axes[0].set_xlabel(label)
        axes[0].set_ylabel('runs')
        axes[1].set_xlabel(label)
        axes[1].set_ylabel('fraction of runs <= x')
        axes[0].set_title(f'{name}: {finite.size} of {values.size} runs finite', fontsize=9)
        return _save(fig, path)
