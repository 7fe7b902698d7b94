"""
Occupancy (docs/method.md).

Rayleigh model, ray casting with transmittance, log-odds map, export.
"""
