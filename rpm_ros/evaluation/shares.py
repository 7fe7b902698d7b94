"""
How sure a share of planning pairs is (RoL, LoR: so many of 200 pairs passed), and two compared.

With 200 pairs a difference of a few pairs is not a difference. Every
function here counts the pairs as independent draws; paths through one
bottleneck pass or fail together, so the real uncertainty is if anything
larger.
"""

from __future__ import annotations

import math


Z_95 = 1.959963984540054  # two-sided 95 % normal quantile


def wilson_interval(successes: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """
    Return the 95 % Wilson score interval (Wilson 1927) of a share ``successes / n``.

    (0, 1) when ``n`` is 0. Its bounds are the shares ``p0`` whose score test just accepts
    what was seen: ``(successes/n - p0)^2 = z^2 p0 (1 - p0) / n``. Unlike
    ``p +- z sqrt(p(1-p)/n)`` it does not shrink to nothing at a share of 0 or 1.
    """
    if n <= 0:
        return 0.0, 1.0
    p, z2 = successes / n, z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def difference_interval(
    a: tuple[int, int], b: tuple[int, int], z: float = Z_95
) -> tuple[float, float, float]:
    """
    Return ``p_a - p_b`` of two independent shares (successes, n) and its 95 % interval.

    Newcombe's (1998) method 10: the hybrid score interval from the two Wilson intervals.
    Zero inside the interval: the two shares cannot be told apart at these counts.
    """
    pa, pb = a[0] / max(a[1], 1), b[0] / max(b[1], 1)
    la, ua = wilson_interval(*a, z)
    lb, ub = wilson_interval(*b, z)
    d = pa - pb
    return d, d - math.hypot(pa - la, ub - pb), d + math.hypot(ua - pa, pb - lb)


def mcnemar_p(a_only: int, b_only: int) -> float:
    """
    Two-sided exact McNemar test.

    The chance of a split of the discordant pairs at least this uneven if both maps were equally
    good (each discordant pair a fair coin); 1 without discordant pairs.
    """
    n, k = a_only + b_only, min(a_only, b_only)
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)
