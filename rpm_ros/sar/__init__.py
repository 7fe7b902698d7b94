"""
Incremental SAR back-projection (docs/method.md).

Field-of-view cells, the back-projection kernels (exact, grouped, torch), the SAR map and its
normalised amplitude. The tiles it stores in are :mod:`rpm_ros.grid`'s.
"""
