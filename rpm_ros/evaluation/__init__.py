"""
Judging maps (docs/evaluation.md).

Obstacle fidelity, usefulness for planning, and how sure a share is.
"""
