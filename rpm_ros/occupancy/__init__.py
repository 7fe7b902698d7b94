"""
Occupancy: Rayleigh model, ray casting with transmittance, log-odds map.

Export (docs/method.md).
"""
