"""Occupancy: Rayleigh model, ray casting with transmittance, log-odds map, export (method.md sections 3-5)."""
