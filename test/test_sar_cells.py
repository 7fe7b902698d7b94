"""The cells a frame back-projects onto: the range and azimuth gates, and nothing outside them."""

import numpy as np
from rpm_ros.sar.cells import cell_centres, cells_in_fov


def _brute_force(origin, yaw, r_min, r_max, fov_deg, res):
    """Every cell of a box larger than the gates, kept where its centre passes them."""
    n = int(np.ceil((r_max + 1.0) / res)) + 2
    ix0, iy0 = int(np.floor(origin[0] / res)), int(np.floor(origin[1] / res))
    gx, gy = np.meshgrid(np.arange(ix0 - n, ix0 + n + 1), np.arange(iy0 - n, iy0 + n + 1))
    c = cell_centres(gx.ravel(), gy.ravel(), res) - origin
    r = np.hypot(c[:, 0], c[:, 1])
    cos_az = (c @ [np.cos(yaw), np.sin(yaw)]) / np.maximum(r, 1e-12)
    keep = (r >= r_min) & (r <= r_max) & (cos_az >= np.cos(np.radians(fov_deg)) - 1e-12)
    return set(zip(gx.ravel()[keep].tolist(), gy.ravel()[keep].tolist()))


def test_cells_in_view_are_exactly_those_whose_centres_pass_the_gates():
    """Any heading (the arc crossing each axis or not), half angles 1-90 deg, three cell sizes."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        origin = rng.uniform(-30, 30, 2)
        yaw = rng.uniform(-7, 7)
        fov = float(rng.choice([90.0, 89.9, 45.0, 10.0, rng.uniform(1, 90)]))
        r_max, res = float(rng.choice([10.0, 3.0, 0.7])), float(rng.choice([0.1, 0.05, 0.2]))
        ix, iy = cells_in_fov(origin, yaw, 0.2, r_max, fov, res)
        got = set(zip(ix.tolist(), iy.tolist()))
        assert len(got) == len(ix)  # each cell once
        assert got == _brute_force(origin, yaw, 0.2, r_max, fov, res), (origin, yaw, fov, r_max)
