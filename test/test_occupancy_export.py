"""
What map_updates carries.

The smallest window holding every changed cell, which patched into the old grid gives the new one.
"""

import numpy as np
from rpm_ros.occupancy.export import changed_window


def test_the_update_window_is_the_bounding_box_of_the_changed_cells_and_patches_old_into_new():
    rng = np.random.default_rng(0)
    old = rng.choice(np.array([-1, 0, 100], np.int8), size=(40, 60))
    new = old.copy()
    for r, c in ((7, 12), (21, 40), (9, 33)):
        new[r, c] = 100 if old[r, c] != 100 else 0  # each of the three changes
    assert changed_window(old, new) == (
        12,
        7,
        40 - 12 + 1,
        21 - 7 + 1,
    )  # x, y, width, height by hand
    x, y, w, h = changed_window(old, new)
    patched = old.copy()
    patched[y: y + h, x: x + w] = new[y: y + h, x: x + w]
    np.testing.assert_array_equal(patched, new)
    assert changed_window(old, old.copy()) is None  # nothing changed: no update
    assert changed_window(None, new) == (0, 0, 60, 40)  # the first grid: all of it
    assert changed_window(old[:30], new) == (0, 0, 60, 40)  # another size: all of it
