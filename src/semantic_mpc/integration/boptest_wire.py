"""BOPTEST's JSON on the wire, with temperatures in kelvin that convert back to degC exactly.

BOPTEST speaks kelvin; the project computes in degC. ``(t + 273.15) - 273.15`` is not ``t``
in binary floating point (the kelvin value near 300 K has a coarser grid, 5.7e-14 K, than the
degC value near 25 degC), and a closed loop that amplifies a 1e-14 K difference (the MPC of
issue 13's July run does) then ends days later kelvins apart from the same run in process.
So the server writes a temperature as the *decimal* sum ``repr(t_degC) + 273.15`` (a JSON
number of at most ~20 significant digits, ``301.453706857278883``) and our client subtracts
273.15 in decimal: the round trip gives back the very same double. Any other client reads the
number as the double nearest to the exact kelvin value, as from any BOPTEST server; and from a
real BOPTEST server our client gets the double nearest to the exact difference.

- :class:`Kelvin`: a degC value to be written in K (pickles; no arithmetic).
- :func:`dumps`: JSON text of a payload, :class:`Kelvin` values as exact decimals.
- :func:`loads`: JSON text -> objects, numbers with a fraction or an exponent as
  :class:`WireFloat` (a float that keeps its text).
- :func:`celsius`: a kelvin value read by :func:`loads` (or any number) -> degC.
"""

from __future__ import annotations

import json
import math
import re
import secrets
from decimal import Context, Decimal
from typing import Any

__all__ = ["KELVIN_OFFSET", "Kelvin", "WireFloat", "celsius", "dumps", "kelvin_text", "loads"]

#: 0 degC in K
KELVIN_OFFSET = 273.15
_K = Decimal("273.15")
#: wide enough that the sum of 273.15 and any double's repr is exact
_EXACT = Context(prec=800)
#: the placeholder of a kelvin value in json.dumps' text (a per-process nonce: no string in a
#: payload, e.g. an echoed client argument, can fake one)
_NONCE = secrets.token_hex(8)
_MARK = f"\x00K{_NONCE}:"
_MARKED = re.compile(rf'"\\u0000K{_NONCE}:(-?[0-9][0-9.E+-]*)"')


def kelvin_text(t_celsius: float) -> str:
    """The exact decimal ``repr(t_celsius) + 273.15`` (a JSON number), e.g. ``301.45``."""
    d = _EXACT.add(Decimal(repr(float(t_celsius))), _K)
    return str(d)


class Kelvin:
    """A temperature held in degC (``.celsius``) and written in K by :func:`dumps`."""

    __slots__ = ("celsius",)

    def __init__(self, t_celsius: float) -> None:
        self.celsius = float(t_celsius)

    def __reduce__(self) -> tuple[Any, tuple[float]]:
        return (Kelvin, (self.celsius,))

    def __float__(self) -> float:
        return self.celsius + KELVIN_OFFSET

    def __repr__(self) -> str:
        return f"Kelvin({self.celsius!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Kelvin) and other.celsius == self.celsius

    def __hash__(self) -> int:
        return hash(("Kelvin", self.celsius))


class WireFloat(float):
    """A JSON number as a float, with the text it was written as (``.text``)."""

    text: str

    def __new__(cls, text: str) -> WireFloat:
        obj = super().__new__(cls, text)
        obj.text = text
        return obj

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        return (WireFloat, (self.text,))


def _default(obj: Any) -> Any:
    if isinstance(obj, Kelvin):
        if not math.isfinite(obj.celsius):
            return None
        return _MARK + kelvin_text(obj.celsius)
    raise TypeError(f"Object of type {type(obj).__name__} is not JSON serializable")


def dumps(obj: Any) -> str:
    """Compact JSON of ``obj`` (no NaN: ValueError), :class:`Kelvin` as exact decimals."""
    text = json.dumps(obj, default=_default, allow_nan=False, ensure_ascii=False,
                      separators=(",", ":"))
    if _NONCE in text:
        text = _MARKED.sub(r"\1", text)
    return text


def loads(raw: str | bytes) -> Any:
    """JSON -> objects; non-integer numbers as :class:`WireFloat` (keeping their text)."""
    return json.loads(raw, parse_float=WireFloat)


def celsius(value: Any) -> float:
    """degC of a kelvin value: exact (decimal) for a :class:`WireFloat`, else ``v - 273.15``."""
    if isinstance(value, Kelvin):
        return value.celsius
    text = getattr(value, "text", None)
    if isinstance(text, str):
        return float(_EXACT.subtract(Decimal(text), _K))
    if isinstance(value, int) and not isinstance(value, bool):
        return float(_EXACT.subtract(Decimal(value), _K))
    return float(value) - KELVIN_OFFSET
