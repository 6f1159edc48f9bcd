"""Numeric helpers: result files hold null for NaN/inf and may miss fields."""
import math


def num(x):
    """A finite-or-NaN float from a JSON value (null, missing, bool, text -> NaN)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return math.nan
    return float(x)


def finite(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def median(values):
    """Median of the finite values, NaN when there are none."""
    v = sorted(x for x in values if finite(x))
    if not v:
        return math.nan
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def minimum(values):
    v = [x for x in values if finite(x)]
    return min(v) if v else math.nan


def get_path(d, *keys):
    """d[k0][k1]... or None when any level is missing or not a dict."""
    for k in keys:
        if not isinstance(d, dict):
            return None
        d = d.get(k)
    return d


def fmt_num(x, spec=".8g"):
    return format(x, spec) if finite(x) else "\u2014"


def fmt_ms(x):
    if not finite(x):
        return "\u2014"
    if abs(x) >= 100:
        return f"{x:.0f}"
    return f"{x:.3g}"


def fmt_gap(x):
    if not finite(x):
        return "\u2014"
    if x == 0:
        return "0"
    if abs(x) < 0.01:
        return f"{x:+.1e}"
    return f"{x:+.2f}"
