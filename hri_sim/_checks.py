"""Checks of numeric options, shared by every stage's configuration so that they all reject the
same things (booleans, NaN, infinities, values below their bound) with the same kind of message.
"""
from __future__ import annotations

import math
import numbers

__all__ = ["check_number", "check_count"]


def check_number(name: str, value, *, bound: float = 0.0, inclusive: bool = False, owner: str = "",
                 unit: str = "") -> float:
    """``value`` as a float if it is a finite real number above ``bound`` (or at it, with
    ``inclusive``); otherwise a ValueError ``"{owner}{name} must be a finite number > {bound}{unit},
    got {value!r}"``. Booleans are not numbers here."""
    ok = (not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
          and (value >= bound if inclusive else value > bound))
    if not ok:
        raise ValueError(f"{owner}{name} must be a finite number {'>=' if inclusive else '>'} {bound:g}{unit}, "
                         f"got {value!r}")
    return float(value)


def check_count(name: str, value, *, at_least: int = 1, owner: str = "", unit: str = "") -> int:
    """``value`` as an int if it is an integer (a Python or NumPy one, not a bool) of at least
    ``at_least``; otherwise a ValueError ``"{owner}{name} must be an int >= {at_least}{unit}, got
    {value!r}"``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < at_least:
        raise ValueError(f"{owner}{name} must be an int >= {at_least}{unit}, got {value!r}")
    return int(value)
