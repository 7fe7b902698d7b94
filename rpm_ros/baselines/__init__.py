"""
Baselines the paper compares against (docs/method.md).

Range-azimuth imaging (``ra``, and ``ra-paper``: the paper's own RA mapping) and CFAR
detection into OctoMap (``cfar``).
"""
