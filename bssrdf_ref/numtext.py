"""Numbers in generated text (docs pages, report tables) that read the same on every machine.

A page regenerated on another machine, or with other library versions, differs from the stored
one by round-off in the last bits of each number. Two consequences, and what this module does
about them:

* a value that rounds to zero must not carry a sign that round-off picks (``-0.00%`` here,
  ``+0.00%`` there): :func:`signed` writes it unsigned;
* a value on a rounding boundary may print one unit apart in its last digit, so a check that a
  page is current compares the numbers in it at a stated tolerance, not the characters:
  :func:`text_differences`.

Examples
--------
>>> signed(-0.004, 2), signed(0.004, 2), signed(1.236, 2), signed(-1.236, 2)
('0.00', '0.00', '+1.24', '-1.24')
>>> text_differences("error -0.00%, total 0.41495", "error +0.00%, total 0.41496")
[]
>>> text_differences("total 0.41495", "total 0.41499")
['number 1: 0.41495 vs 0.41499 (tolerance 1e-05)']
"""

from __future__ import annotations

import math
import re

__all__ = ["signed", "text_differences", "NUMBER"]

#: a number as pages print it: optional sign, digits, optional decimals and exponent
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def signed(value: float, decimals: int) -> str:
    """``value`` with ``decimals`` decimals and an explicit sign, except that a value which rounds
    to zero is written ``0.00`` (no sign for round-off to choose)."""
    text = f"{value:+.{decimals}f}"
    return text[1:] if float(text) == 0.0 else text


def _last_place(token: str) -> float:
    """One unit in the last printed digit of ``token`` (1 for an integer), scaled by its exponent."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (-decimals + (int(exponent) if exponent else 0))


def text_differences(a: str, b: str, places: float = 1.0, max_listed: int = 5) -> list[str]:
    """Where texts ``a`` and ``b`` differ: the words between numbers must be equal, and each pair
    of numbers must agree within ``places`` units in the last printed digit of the coarser one.
    Returns a list of differences (empty when the texts agree), at most ``max_listed`` long."""
    words_a, words_b = NUMBER.split(a), NUMBER.split(b)
    nums_a, nums_b = NUMBER.findall(a), NUMBER.findall(b)
    if len(nums_a) != len(nums_b) or words_a != words_b:
        line = next((i for i, (x, y) in enumerate(zip(a.splitlines(), b.splitlines())) if
                     NUMBER.sub("#", x) != NUMBER.sub("#", y)), min(len(a.splitlines()), len(b.splitlines())))
        return [f"the text differs at line {line + 1} (beyond its numbers)"]
    out = []
    for i, (x, y) in enumerate(zip(nums_a, nums_b)):
        tol = places * max(_last_place(x), _last_place(y))
        if not math.isclose(float(x), float(y), rel_tol=0.0, abs_tol=tol * (1 + 1e-9)):
            out.append(f"number {i + 1}: {x} vs {y} (tolerance {tol:g})")
            if len(out) >= max_listed:
                break
    return out
