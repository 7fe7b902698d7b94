"""Poses: SE(3) helpers and per-chirp pose interpolation (method.md section 6)."""
