"""
Baselines the paper compares against (docs/method.md).

range-azimuth imaging, and CFAR detection into OctoMap.
"""
