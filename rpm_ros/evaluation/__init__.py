"""Judging maps (evaluation.md): obstacle fidelity, and later planning usefulness."""
