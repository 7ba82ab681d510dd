"""Numbers printed for people: 4 significant digits, a unit beside the value, no rounding noise.

Terminal and Markdown output go through ``value``; JSON, CSV and Parquet keep full precision.
A value whose magnitude is below ``NOISE`` (absolute) or below ``NOISE_RELATIVE`` times the
largest of the vector it belongs to is floating-point rounding, not a measurement: it prints as 0.
"""

from __future__ import annotations

import math

NOISE = 1e-12
NOISE_RELATIVE = 1e-10


def _number(x: float, scale: float) -> str:
    if not math.isfinite(x):
        return str(x)
    if abs(x) < NOISE or abs(x) < NOISE_RELATIVE * scale:
        return "0"
    return f"{x:.4g}"


def value(v, unit: str | None = None) -> str:
    """``v`` with 4 significant digits (lists element by element), "-" for None, then the unit."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (list, tuple)):
        nums = [abs(float(x)) for x in v if isinstance(x, (int, float)) and not isinstance(x, bool) and x is not None]
        scale = max((x for x in nums if math.isfinite(x)), default=0.0)
        text = "[" + ", ".join("-" if x is None else _number(float(x), scale) if isinstance(x, (int, float)) else str(x) for x in v) + "]"
    elif isinstance(v, float):
        text = _number(v, abs(v))
    else:
        text = str(v)
    return f"{text} {unit}" if unit and unit != "-" else text
