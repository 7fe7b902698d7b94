"""Baselines the paper compares against (method.md section 8): range-azimuth imaging (CFAR: not yet)."""
