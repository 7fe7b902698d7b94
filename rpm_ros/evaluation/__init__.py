"""
Judging maps (docs/evaluation.md).

Obstacle fidelity (:mod:`.fidelity`), usefulness for planning (:mod:`.planning`), how sure a
share is (:mod:`.shares`), and a comparison's tables (:mod:`.comparison`).
"""
