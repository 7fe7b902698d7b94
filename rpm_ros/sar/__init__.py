"""
Incremental SAR back-projection (docs/method.md).

tiles, field-of-view cells, kernels, the SAR map.
"""
