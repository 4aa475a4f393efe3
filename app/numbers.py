"""One way to show numbers on every tab: engineering notation with units, fixed
decimals per quantity, a true minus sign, never ``-0.000``, no float noise.

The data stay SI (the browser's sources, the CSV and JSON downloads, the URL); what
is printed goes through here: ``eng(19045000, "N/m")`` is ``19.045 MN/m``,
``eng(2.06e11, "Pa")`` is ``206 GPa``, ``eng(8.4e-5, "m²")`` is ``84 mm²``;
``fixed(-1e-5 * MM, 3)`` is ``0.000``. Lengths are shown in mm and angles in mrad
(`MM`, `MRAD`, the plots' axes use the same factors, app/plotting.py).
"""

from __future__ import annotations

import math

MINUS = "\u2212"
#: display factors: a length in mm, an angle in mrad (the data stay in m and rad)
MM = MRAD = 1e3
#: significant digits a control keeps: the article gives its stiffnesses to five
#: (22.102e6 N/m); a fit of a measured curve tells no more (its R² is in the table)
SIGNIFICANT = 5
#: the number format of the sidebar's typed entries (numbro): grouped thousands, no
#: leading '+', no exponent, up to six decimals
INPUT_FORMAT = "0,0.[000000]"

_PREFIXES = {-12: "p", -9: "n", -6: "µ", -3: "m", 0: "", 3: "k", 6: "M", 9: "G", 12: "T"}
#: units whose prefix applies to a squared or divided base: unit -> (base, power).
#: "N/m" is prefixed on N (19.045 MN/m), "m²" squares the prefix (84 mm²)
_POWERS = {"m²": ("m", 2), "m³": ("m", 3), "m⁴": ("m", 4)}


def significant(x: float, digits: int = SIGNIFICANT) -> float:
    """``x`` to ``digits`` significant digits (300467735.0317238 -> 300470000.0): what is
    stored, shown and put in the URL for a value a fit or a computation gives."""
    if not isinstance(x, (int, float)) or not math.isfinite(x) or x == 0:
        return x
    return float(f"{x:.{digits}g}")


def _sign(s: str) -> str:
    s = s.replace("-", MINUS)
    # a value that rounds to zero is zero: never "−0.000"
    if s.startswith(MINUS) and not any(ch in "123456789" for ch in s):
        s = s[1:]
    return s


def fixed(x: float, decimals: int = 3) -> str:
    """``x`` with ``decimals`` decimals, a true minus sign, ``0.000`` never negative;
    "—" for a missing (None or NaN) value."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return _sign(f"{x:.{decimals}f}")


def eng(x: float, unit: str = "", digits: int = SIGNIFICANT) -> str:
    """``x`` (SI) in engineering notation with ``unit`` prefixed: at most ``digits``
    significant digits, trailing zeros dropped (19045000 N/m -> "19.045 MN/m",
    2.06e11 Pa -> "206 GPa", 8.4e-5 m² -> "84 mm²", 0.002 m -> "2 mm")."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—" if x is None or math.isnan(x) else _sign(f"{x}") + (f" {unit}" if unit else "")
    base, power = _POWERS.get(unit, (unit, 1))
    x = significant(float(x), digits)
    if x == 0:
        return f"0 {unit}".strip()
    e3 = 3 * math.floor(math.log10(abs(x)) / (3 * power))
    e3 = max(-12, min(12, e3))
    if not base or (base == "rad" and e3 > 0) or base in ("kg", "s") and e3 > 0:
        e3 = 0  # no "k" on a mass or a time: 2500 kg, not 2.5 Mg
    mant = significant(x / 10.0 ** (e3 * power), digits)
    text = f"{mant:.{digits}g}"
    if "e" in text:  # 1e+03 after rounding: print it as a plain number
        text = f"{mant:.0f}"
    prefix = _PREFIXES[e3] if base else ""
    label = f"{prefix}{unit}" if unit else ""
    return _sign(text) + (f" {label}" if label else "")


def length(x_m: float, decimals: int = 3) -> str:
    """A length (m) in mm with ``decimals`` decimals: "3.861 mm"."""
    return f"{fixed(x_m * MM, decimals)} mm"


def angle(x_rad: float, decimals: int = 3) -> str:
    """An angle (rad) in mrad with ``decimals`` decimals: "7.347 mrad"."""
    return f"{fixed(x_rad * MRAD, decimals)} mrad"


def frequency(f_hz: float, decimals: int = 2) -> str:
    """A frequency with two decimals everywhere: "20.41 Hz"."""
    return f"{fixed(f_hz, decimals)} Hz"


def order(x: float) -> str:
    """The order of a small relative error, as a class reads it: 1.11e-14 -> "1e-14",
    0.0023 -> "2e-3"; "0" when it is zero, "—" when there is none."""
    if x is None or not math.isfinite(x):
        return "—"
    if x == 0:
        return "0"
    mant, exp = f"{abs(x):.0e}".split("e")
    return _sign(f"{'-' if x < 0 else ''}{mant}e{int(exp)}")


def ratio(x: float, decimals: int = 4) -> str:
    """A dimensionless goodness (R²) with four decimals everywhere: "0.5596"."""
    return fixed(x, decimals)
