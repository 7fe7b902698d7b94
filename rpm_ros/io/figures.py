"""
Figures a person reads.

Maps in metres with a colour bar or legend, titles, cropped to what was mapped.

matplotlib (Agg, no display needed). Every map is drawn in its own frame's
coordinates (x right, y up, metres); occupancy as P(occupied) from white
(free) to black (occupied) with unknown cells in a pale blue-grey; SAR
amplitude in dB.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rpm_ros.occupancy.grid_map import GridMap


UNKNOWN = '#c9d3df'  # unknown cells
TRAJECTORY = '#1f5fd1'
WALLS = '#d62728'
MARGIN_M = 0.5  # around what was mapped
DPI = 130


def _plt():
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


def extent(grid: GridMap) -> list[float]:
    """``imshow`` extent of a grid [m]: left, right, bottom, top."""
    x0, y0 = grid.origin
    h, w = grid.shape
    return [x0, x0 + w * grid.resolution, y0, y0 + h * grid.resolution]


def known_box(
    *grids: GridMap, margin: float = MARGIN_M
) -> tuple[tuple[float, float], tuple[float, float]]:
    """
    Return the x and y limits [m] around every known cell of ``grids``.

    A grid that knows no cell gives its whole extent.
    """
    lo, hi = np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
    for g in grids:
        rows, cols = np.nonzero(~np.isnan(g.probability))
        if len(rows) == 0:
            rows, cols = np.array([0, g.shape[0] - 1]), np.array([0, g.shape[1] - 1])
        xy = g.centres(rows, cols)
        lo = np.minimum(lo, xy.min(axis=0) - g.resolution / 2)
        hi = np.maximum(hi, xy.max(axis=0) + g.resolution / 2)
    return (lo[0] - margin, hi[0] + margin), (lo[1] - margin, hi[1] + margin)


def _occupancy(ax, grid: GridMap, title: str):
    plt = _plt()
    cmap = plt.get_cmap('gray_r').with_extremes(bad=UNKNOWN)
    image = ax.imshow(
        np.ma.masked_invalid(grid.probability),
        origin='lower',
        extent=extent(grid),
        cmap=cmap,
        vmin=0.0,
        vmax=1.0,
        interpolation='nearest',
    )
    ax.set_facecolor(UNKNOWN)  # beyond the grid nothing is known either
    _axes(ax, title)
    return image


def _axes(ax, title: str) -> None:
    ax.set_title(title, fontsize=10)
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal')


def _unknown_patch():
    from matplotlib.patches import Patch

    return Patch(facecolor=UNKNOWN, edgecolor='0.5', label='unknown')


def _trajectory_legend(axes: list, trajectory_xy, lw: float) -> None:
    """Draw the trajectory (if any) on each of ``axes``; the first gets the legend with unknown."""
    handles = [_unknown_patch()]
    if trajectory_xy is not None:
        for ax in axes:
            (line,) = ax.plot(
                *trajectory_xy[:, :2].T, color=TRAJECTORY, lw=lw, label='trajectory'
            )
        handles.append(line)
    axes[0].legend(handles=handles, loc='upper right', fontsize=8)


def _size(
    xlim, ylim, panels: int = 1, vertical: bool = False, extra: float = 1.4
) -> tuple[float, float]:
    """Figure size [in] for ``panels`` maps of that extent, each at most about 7 in wide."""
    w, h = xlim[1] - xlim[0], ylim[1] - ylim[0]
    scale = min(7.0 / max(w, 1e-3), 5.0 / max(h, 1e-3))
    pw, ph = max(w * scale, 2.5), max(h * scale, 2.0)
    if vertical:
        return pw + extra, ph * panels + 0.6 * panels
    return pw * panels + extra, ph + 1.0


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, bbox_inches='tight')
    _plt().close(fig)
    return path


def amplitude_db(amplitude: np.ndarray, span_db: float = 40.0) -> tuple[np.ndarray, float, float]:
    """
    20 log10 of the amplitude (NaN where nothing was counted) and the colour range.

    The 99.5th percentile and ``span_db`` below it [dB re 1 ADC count].
    """
    db = np.where(amplitude > 0, 20 * np.log10(np.maximum(amplitude, 1e-12)), np.nan)
    top = float(np.nanpercentile(db, 99.5)) if np.any(amplitude > 0) else 0.0
    return db, top - span_db, top


def sar_figure(
    path: str | Path,
    grid: GridMap,
    amplitude: np.ndarray,
    trajectory_xy: np.ndarray | None = None,
    title: str = 'SAR amplitude',
) -> Path:
    """
    Draw the SAR map's normalised amplitude [dB] on ``grid``'s cells to ``path``; return the path.

    With the trajectory, if given.
    """
    plt = _plt()
    xlim, ylim = known_box(grid)
    fig, ax = plt.subplots(figsize=_size(xlim, ylim))
    _sar_panel(fig, ax, grid, amplitude, title)
    if trajectory_xy is not None:
        ax.plot(
            trajectory_xy[:, 0], trajectory_xy[:, 1], color='#4fc3f7', lw=1.0, label='trajectory'
        )
        ax.legend(loc='upper right', fontsize=8)
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)
    return _save(fig, path)


def _sar_panel(fig, ax, grid: GridMap, amplitude: np.ndarray, title: str) -> None:
    plt = _plt()
    db, low, top = amplitude_db(amplitude)
    cmap = plt.get_cmap('inferno').with_extremes(bad='black')
    image = ax.imshow(
        np.ma.masked_invalid(db),
        origin='lower',
        extent=extent(grid),
        cmap=cmap,
        vmin=low,
        vmax=top,
        interpolation='nearest',
    )
    ax.set_facecolor('black')
    _axes(ax, title)
    fig.colorbar(image, ax=ax, shrink=0.8, label='amplitude [dB re 1 ADC count]')


def occupancy_figure(
    path: str | Path,
    grid: GridMap,
    trajectory_xy: np.ndarray | None = None,
    title: str = 'Occupancy',
) -> Path:
    """Draw the occupancy map (P(occupied), unknown pale), trajectory and legend; return path."""
    plt = _plt()
    xlim, ylim = known_box(grid)
    fig, ax = plt.subplots(figsize=_size(xlim, ylim))
    image = _occupancy(ax, grid, title)
    fig.colorbar(image, ax=ax, shrink=0.8, label='P(occupied)')
    _trajectory_legend([ax], trajectory_xy, lw=1.2)
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)
    return _save(fig, path)


def scene_figure(
    path: str | Path, gt: GridMap, walls: list[np.ndarray], trajectory_xy: np.ndarray, title: str
) -> Path:
    """
    Draw a simulated scene to ``path`` and return the path.

    The LiDAR ground truth, the scene's walls (each an (N, 2) polyline [m]) and the true
    trajectory.
    """
    plt = _plt()
    xlim, ylim = known_box(gt)
    for w in walls:  # walls the LiDAR never saw still belong in the picture
        xlim = (min(xlim[0], w[:, 0].min() - MARGIN_M), max(xlim[1], w[:, 0].max() + MARGIN_M))
        ylim = (min(ylim[0], w[:, 1].min() - MARGIN_M), max(ylim[1], w[:, 1].max() + MARGIN_M))
    fig, ax = plt.subplots(figsize=_size(xlim, ylim))
    image = _occupancy(ax, gt, title)
    fig.colorbar(image, ax=ax, shrink=0.8, label='ground truth P(occupied)')
    handles = [_unknown_patch()]
    for k, w in enumerate(walls):
        (line,) = ax.plot(
            w[:, 0],
            w[:, 1],
            color=WALLS,
            lw=0.9,
            alpha=0.8,
            label='scene surfaces' if k == 0 else None,
        )
        if k == 0:
            handles.append(line)
    handles += ax.plot(
        trajectory_xy[:, 0], trajectory_xy[:, 1], color=TRAJECTORY, lw=1.2, label='trajectory'
    )
    ax.legend(handles=handles, loc='upper right', fontsize=8)
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)
    return _save(fig, path)


def panels_figure(
    path: str | Path,
    grids: dict[str, GridMap],
    crop_to: GridMap | None = None,
    suptitle: str | None = None,
) -> Path:
    """
    Several occupancy maps of one place side by side (one under the other when wider than tall).

    Shared axes, one colour bar; cropped to ``crop_to``'s known cells (default: all of them).
    """
    plt = _plt()
    xlim, ylim = known_box(crop_to) if crop_to is not None else known_box(*grids.values())
    vertical = (xlim[1] - xlim[0]) > 1.6 * (ylim[1] - ylim[0])
    n = len(grids)
    fig, axes = plt.subplots(
        n if vertical else 1,
        1 if vertical else n,
        sharex=True,
        sharey=True,
        figsize=_size(xlim, ylim, n, vertical),
        squeeze=False,
    )
    image = None
    for ax, (title, grid) in zip(axes.ravel(), grids.items()):
        image = _occupancy(ax, grid, title)
        ax.set_xlim(xlim)
        ax.set_ylim(ylim)
    for ax in axes.ravel()[:-1] if vertical else axes.ravel()[1:]:
        ax.set_xlabel('' if vertical else 'x [m]')
        if not vertical:
            ax.set_ylabel('')
    fig.colorbar(image, ax=list(axes.ravel()), shrink=0.8, label='P(occupied)')
    axes.ravel()[0].legend(handles=[_unknown_patch()], loc='upper right', fontsize=8)
    if suptitle:
        fig.suptitle(suptitle)
    return _save(fig, path)


def overview_figure(
    path: str | Path,
    grid: GridMap,
    amplitude: np.ndarray,
    gt: GridMap,
    trajectory_xy: np.ndarray | None = None,
) -> Path:
    """
    Draw SAR amplitude, occupancy map and LiDAR ground truth side by side; return the path.

    All three on the ground truth's extent.
    """
    plt = _plt()
    xlim, ylim = known_box(gt, grid)
    vertical = (xlim[1] - xlim[0]) > 1.6 * (ylim[1] - ylim[0])
    fig, axes = plt.subplots(
        3 if vertical else 1,
        1 if vertical else 3,
        sharex=True,
        sharey=True,
        figsize=_size(xlim, ylim, 3, vertical, extra=2.5),
        squeeze=False,
    )
    a, o, g = axes.ravel()
    _sar_panel(fig, a, grid, amplitude, 'SAR amplitude')
    fig.colorbar(
        _occupancy(o, grid, 'Occupancy map (rpm_ros)'), ax=o, shrink=0.8, label='P(occupied)'
    )
    fig.colorbar(_occupancy(g, gt, 'LiDAR ground truth'), ax=g, shrink=0.8, label='P(occupied)')
    _trajectory_legend([o, g], trajectory_xy, lw=1.0)
    for ax in axes.ravel():
        ax.set_xlim(xlim)
        ax.set_ylim(ylim)
    if vertical:
        for ax in axes.ravel()[:-1]:
            ax.set_xlabel('')
    return _save(fig, path)


def paths_figure(path: str | Path, gt: GridMap, est: GridMap, examples: list) -> Path:
    """
    Draw the ground truth and the radar map with example paths planned on each.

    The examples are :func:`planning_metrics`', in cells of the two maps' common window.
    """
    from rpm_ros.evaluation.planning import common_window

    g, e = common_window(gt, est)
    r = gt.resolution
    origin = (min(gt.origin[0], est.origin[0]), min(gt.origin[1], est.origin[1]))
    grids = {'LiDAR ground truth': GridMap(g, origin, r), 'radar map': GridMap(e, origin, r)}
    plt = _plt()
    xlim, ylim = known_box(*grids.values())
    vertical = (xlim[1] - xlim[0]) > 1.6 * (ylim[1] - ylim[0])
    fig, axes = plt.subplots(
        2 if vertical else 1,
        1 if vertical else 2,
        sharex=True,
        sharey=True,
        figsize=_size(xlim, ylim, 2, vertical),
        squeeze=False,
    )
    for ax, (title, grid) in zip(axes.ravel(), grids.items()):
        image = _occupancy(ax, grid, title)
        for on_radar, on_gt in examples:
            for cells, colour in ((on_radar, TRAJECTORY), (on_gt, WALLS)):
                if cells:
                    rc = np.asarray(cells, float)
                    ax.plot(
                        origin[0] + (rc[:, 1] + 0.5) * r,
                        origin[1] + (rc[:, 0] + 0.5) * r,
                        color=colour,
                        lw=1.0,
                    )
        ax.set_xlim(xlim)
        ax.set_ylim(ylim)
    from matplotlib.lines import Line2D

    handles = [
        Line2D([], [], color=TRAJECTORY, label='planned on the radar map'),
        Line2D([], [], color=WALLS, label='planned on the ground truth'),
        _unknown_patch(),
    ]
    axes.ravel()[0].legend(handles=handles, loc='upper right', fontsize=8)
    fig.colorbar(image, ax=list(axes.ravel()), shrink=0.8, label='P(occupied)')
    return _save(fig, path)


def sweep_figure(
    path: str | Path,
    param: str,
    rows: list[dict],
    plateau: dict | None = None,
    estimate: float | None = None,
) -> Path:
    """
    F-score (with precision and recall) against the swept value.

    The best-F plateau shaded and the estimate from the data marked: the paper's sigma figure.
    """
    plt = _plt()
    values = np.array([r['value'] for r in rows], float)
    order = np.argsort(values)
    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    for key, style in (
        ('fscore', {'color': 'k', 'marker': 'o', 'lw': 1.6, 'label': 'F-score'}),
        ('precision', {'color': '#2ca02c', 'marker': '.', 'lw': 0.9, 'ls': '--',
                       'label': 'precision'}),
        ('recall', {'color': '#9467bd', 'marker': '.', 'lw': 0.9, 'ls': ':', 'label': 'recall'}),
    ):
        ax.plot(values[order], np.array([r[key] for r in rows], float)[order], **style)
    if plateau:
        inside = np.array(plateau['values'], float)
        ax.axvspan(
            inside.min(),
            inside.max(),
            color='#ffdd57',
            alpha=0.35,
            label='best-F plateau (within 0.02)',
        )
    if estimate is not None:
        ax.axvline(
            estimate,
            color=WALLS,
            ls='--',
            lw=1.2,
            label=f'estimate from the data ({estimate:.3g})',
        )
    if values.min() > 0 and values.max() / values.min() > 10:
        from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

        ax.set_xscale('log')
        ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f'{v:g}'))
        ax.xaxis.set_minor_formatter(NullFormatter())
    unit = ' [ADC counts]' if param.endswith('sigma_a') else ''
    ax.set_xlabel(f'{param}{unit}')
    ax.set_ylabel('score at 0.2 m')
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.set_title(f'Obstacle fidelity against {param}', fontsize=10)
    ax.legend(fontsize=8, loc='lower right')
    return _save(fig, path)


def bars_figure(
    path: str | Path, xlabel: str, labels: list[str], series: dict[str, list[float]], title: str
) -> Path:
    """
    Draw one bar panel per metric (an ablation, say) and return the path.

    ``series``: name with unit -> one value per label.
    """
    plt = _plt()
    fig, axes = plt.subplots(1, len(series), figsize=(3.2 * len(series), 3.2), squeeze=False)
    for ax, (name, vals) in zip(axes.ravel(), series.items()):
        ax.plot(labels, vals, marker='o', color='k')
        ax.set_xlabel(xlabel)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)
