"""Poses: SE(3) helpers and per-chirp pose interpolation (docs/method.md)."""
