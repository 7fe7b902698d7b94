"""
Metric reports as strict JSON.

A distance that does not exist is ``null``, never ``Infinity``.

The Chamfer and Hausdorff distances of a map with no occupied cell are
infinite (:func:`rpm_ros.evaluation.fidelity.point_metrics`); Python's
``json`` would write ``Infinity``, which RFC 8259 parsers (jq, JavaScript,
most other languages) refuse. ``n_map`` / ``n_gt`` beside them say why.
"""

from __future__ import annotations

import json
import math
from typing import Any


def finite_or_none(value: Any) -> Any:
    """Return ``value`` with every non-finite float in nested dicts, lists and tuples as None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    return value


def dumps(report: Any) -> str:
    """``report`` as indented, strict JSON (non-finite floats as ``null``)."""
    return json.dumps(finite_or_none(report), indent=2, allow_nan=False)
