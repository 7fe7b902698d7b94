"""Occupancy: Rayleigh model, ray casting with transmittance, log-odds map, export (docs/method.md)."""
