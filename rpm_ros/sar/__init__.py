"""Incremental SAR back-projection (method.md section 2): tiles, field-of-view cells, kernels, the SAR map."""
