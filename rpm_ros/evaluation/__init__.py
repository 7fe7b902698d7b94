"""Judging maps (docs/evaluation.md): obstacle fidelity, usefulness for planning, and how sure a share is."""
