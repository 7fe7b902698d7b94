"""Figures: metres on the axes, a colour bar with units, a legend, cropped to what was mapped."""

import numpy as np
import pytest
from rpm_ros.io import figures
from rpm_ros.occupancy.grid_map import GridMap


@pytest.fixture
def drawn(monkeypatch):
    """Return the matplotlib figures the module saves, kept open for inspection."""
    kept = []
    monkeypatch.setattr(figures, '_save', lambda fig, path: kept.append(fig) or path)
    yield kept
    import matplotlib.pyplot as plt

    plt.close('all')


def _grid():
    p = np.full((40, 60), np.nan)  # 0.1 m cells from (-2, 1): 6 m x 4 m
    p[10:20, 5:45] = 0.1  # known: x -1.5 .. 2.5, y 2.0 .. 3.0
    p[10, 5:45] = 0.9
    return GridMap(p, (-2.0, 1.0), 0.1)


def test_occupancy_figure_is_in_metres_cropped_to_the_known_cells_with_a_legend(drawn):
    grid = _grid()
    figures.occupancy_figure('unused.png', grid, np.array([[-1.0, 2.5], [2.0, 2.5]]))
    fig = drawn[0]
    ax, bar = fig.axes
    assert ax.get_xlabel() == 'x [m]' and ax.get_ylabel() == 'y [m]'
    assert bar.get_ylabel() == 'P(occupied)'
    assert ax.get_xlim() == pytest.approx(
        (-1.5 - 0.5, 2.5 + 0.5)
    ) and ax.get_ylim() == pytest.approx((1.5, 3.5))
    assert ax.images[0].get_extent() == pytest.approx([-2.0, 4.0, 1.0, 5.0])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ['unknown', 'trajectory']


def test_sar_figure_shows_amplitude_in_db_over_forty_db():
    amplitude = np.zeros((40, 60))
    amplitude[10:20, 5:45] = 10.0
    amplitude[12, 7] = 1000.0
    db, low, top = figures.amplitude_db(amplitude)
    assert np.isnan(db[0, 0]) and db[10, 5] == pytest.approx(20.0)
    assert top == pytest.approx(np.percentile(db[amplitude > 0], 99.5)) and top - low == 40.0


def test_sar_figure_has_a_db_colour_bar(drawn):
    amplitude = np.zeros((40, 60))
    amplitude[10:20, 5:45] = 10.0
    figures.sar_figure('unused.png', _grid(), amplitude)
    assert drawn[0].axes[1].get_ylabel() == 'amplitude [dB re 1 ADC count]'


def test_panels_share_axes_and_one_colour_bar(drawn):
    grid = _grid()
    figures.panels_figure(
        'unused.png', {'LiDAR ground truth': grid, 'SAR': grid, 'RA': grid}, crop_to=grid
    )
    fig = drawn[0]
    maps = [ax for ax in fig.axes if ax.images]
    assert [ax.get_title() for ax in maps] == ['LiDAR ground truth', 'SAR', 'RA']
    assert all(ax.get_xlim() == maps[0].get_xlim() for ax in maps) and len(fig.axes) == 4


def test_sweep_figure_marks_the_plateau_and_the_estimate(drawn):
    rows = [
        {'value': v, 'fscore': f, 'precision': 0.9, 'recall': 0.8}
        for v, f in ((20, 0.7), (50, 0.9), (300, 0.5))
    ]
    figures.sweep_figure('unused.png', 'occupancy.sigma_a', rows, {'values': [50]}, 42.0)
    ax = drawn[0].axes[0]
    assert ax.get_xscale() == 'log' and ax.get_xlabel() == 'occupancy.sigma_a [ADC counts]'
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert 'best-F plateau (within 0.02)' in texts and 'estimate from the data (42)' in texts
    assert list(ax.lines[0].get_xdata()) == [20, 50, 300] and list(ax.lines[0].get_ydata()) == [
        0.7,
        0.9,
        0.5,
    ]
