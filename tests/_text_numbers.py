"""Compare a generated text file with its committed copy portably: every non-numeric part of
the text exactly, every number to a stated tolerance.

A generated file cannot be compared byte for byte across machines: its numbers come out of
floating-point code whose last bits depend on the machine (numpy's AVX-512 kernels of arcsin,
arccos, arctan2, exp, tan differ from its baseline ones by 1 ulp here, and SVML's documented
bound is 4 ulp; glibc's libm by up to 1 ulp between versions; an arm64 compiler may contract
a * b + c into one fused multiply-add). Issue 17: ``"angle_offset": -0.3497732589443776``
committed and ``-0.34977325894437766`` regenerated elsewhere; here NPY_DISABLE_CPU_FEATURES=
"X86_V4 X86_V3 AVX512_ICL" (numpy 2.4's names) changes hexarot.urdf and delta.json likewise.

The tolerances of the robot_description files (URDF, sidecar JSON, 6-RUS JSON, MJCF):

* :data:`RTOL` = 1e-12 (relative). Each number is the result of n <~ 100 floating-point
  operations (a few rotation products, sums of positions, a closed-form inverse kinematics
  with asin/atan2, inertias m l^2 / 12) on inputs of magnitude <~ 1 (lengths <= 1.5 m, angles
  <= pi, unit vectors). Each operation rounds by <= eps / 2 (eps = 2.2e-16) and a
  transcendental call differs by <= 4 ulp between machines, so one machine's number differs
  from another's by <~ 2 n eps = 4.4e-14 relative (condition ~1: the cancelling cases are the
  absolute floor's). 1e-12 is 20x that worst case; measured 8.4e-16 (the Delta's reference motor
  angle, 4 ulp, between numpy's AVX-512 and baseline kernels: NPY_DISABLE_CPU_FEATURES=
  "X86_V4 X86_V3 AVX512_ICL"), 1200x below. A real change of geometry is caught: 1e-12 of a
  1 m length is 1e-12 m, six orders below a 1 um change of a design parameter.
* :data:`ATOL` = 1e-13 (absolute floor, in the files' SI units). A number that should be 0 is a
  difference of quantities of magnitude M <~ 1 (m, rad, rotation entries): its round-off is
  n eps M / 2 = 1.1e-14 on each machine, 2.2e-14 between two (cos(pi / 2) * L gives 1e-17
  here and may give -3e-18 there); the MJCF's 15 decimals add one rounding quantum, 1e-15.
  1e-13 is 4.5x that worst case (largest absolute difference measured: 3.3e-16); it tells the
  files' smallest constants apart (MuJoCo solver tolerance 1e-12, armature 1e-10,
  massless-link bound 1e-9).
* URDF ``rpy`` angles are compared modulo 2 pi (:data:`URDF_RPY`): scipy's matrix to
  Euler conversion gives a yaw of exactly +pi or -pi (the same rotation) by the sign of a
  round-off-sized quaternion product; changing hexarot.urdf's socket axes by 1-3 ulp flips it
  (checked in test_text_numbers.py).
* Integers (no ``.``, no exponent) are compared exactly, and an integer never matches a float
  (``1`` and ``1.0`` are different JSON). Numbers inside names (``leg1_ball``, ``rus6``) are
  text: a digit after a letter, digit, ``_`` or ``.`` does not start a number.

``printed=True`` is for numbers rounded for people (the report's "%.4g"): one unit of the last
printed digit is added to the tolerance (a difference far below it moves a value across a
rounding boundary), and integers are compared like the other numbers ("84" is "%.3g" of 84.02).
"""

from __future__ import annotations

import bisect
import math
import re
from collections.abc import Iterator

#: relative tolerance of a generated number (derivation in the module docstring)
RTOL = 1e-12
#: absolute floor, for numbers that should be 0 (derivation in the module docstring)
ATOL = 1e-13
#: a number: not glued to a name before or after it (``leg1_ball``, ``rus6``, ``x86_64``)
NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![\w.])")
#: the angles of a URDF origin, each defined modulo 2 pi
URDF_RPY = re.compile(r'\brpy="([^"]*)"')


def _is_integer(token: str) -> bool:
    return not any(c in token for c in ".eE")


def _last_digit(token: str) -> float:
    """One unit of the last written digit of ``token`` ("0.0753" -> 1e-4, "84" -> 1)."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2])
    return 10.0 ** (int(exponent or 0) - decimals)


def _tokens(text: str, periodic: re.Pattern | None) -> Iterator[tuple[str, str, bool]]:
    """(text before, number, periodic?) for each number of ``text``, then (rest, "", False)."""
    spans = [m.span(1) for m in periodic.finditer(text)] if periodic is not None else []
    starts = [a for a, _ in spans]
    end = 0
    for m in NUMBER.finditer(text):
        i = bisect.bisect_right(starts, m.start()) - 1
        inside = i >= 0 and m.start() < spans[i][1]
        yield text[end:m.start()], m.group(), inside
        end = m.end()
    yield text[end:], "", False


def _where(text: str, pos: int) -> str:
    line = text.count("\n", 0, pos) + 1
    start = text.rfind("\n", 0, pos) + 1
    stop = text.find("\n", pos)
    return f"line {line}: {text[start:stop if stop >= 0 else None].strip()[:160]!r}"


def text_differences(expected: str, actual: str, *, rtol: float = RTOL, atol: float = ATOL,
                     printed: bool = False, periodic: re.Pattern | None = URDF_RPY,
                     limit: int = 10) -> list[str]:
    """The differences of ``actual`` from ``expected`` (at most ``limit``): a different
    non-numeric part, a missing or extra number, an integer that differs, or a number
    ``y`` with ``|x - y| > rtol max(|x|, |y|) + atol`` (plus one unit of the last printed
    digit if ``printed``); numbers inside a ``periodic`` match's group 1 are angles compared
    modulo 2 pi. An empty list: the same text to the tolerance."""
    out: list[str] = []
    pos = 0
    a_tokens = _tokens(actual, periodic)
    for k, (text_e, num_e, angle) in enumerate(_tokens(expected, periodic)):
        text_a, num_a, _ = next(a_tokens, ("", "", False))
        where = _where(expected, pos + len(text_e))
        pos += len(text_e) + len(num_e)
        if text_e != text_a:
            out.append(f"text differs at {where}: {text_e[-60:]!r} != {text_a[-60:]!r}")
            break  # the rest is misaligned
        if bool(num_e) != bool(num_a):
            out.append(f"number {k}: {num_e or 'none'} != {num_a or 'none'} (a number is "
                       f"missing or extra) at {where}")
            break
        if not num_e:
            continue
        if not printed and (_is_integer(num_e) or _is_integer(num_a)):
            if num_e != num_a:
                out.append(f"number {k}: {num_e} != {num_a} (integers are exact; an integer "
                           f"never matches a float) at {where}")
            continue
        x, y = float(num_e), float(num_a)
        tol = rtol * max(abs(x), abs(y)) + atol
        if printed:
            tol += max(_last_digit(num_e), _last_digit(num_a))
        diff = abs(math.remainder(x - y, 2.0 * math.pi)) if angle else abs(x - y)
        if not diff <= tol:
            out.append(f"number {k}: {num_e} != {num_a} (|difference| {diff:.3g} > "
                       f"tolerance {tol:.3g}{', modulo 2 pi' if angle else ''}) at {where}")
        if len(out) >= limit:
            break
    else:
        rest = "".join(t + n for t, n, _ in a_tokens)
        if rest:
            out.append(f"actual has more text after the end of expected: {rest[:80]!r}")
    return out


def assert_same_text(expected: str, actual: str, what: str = "", **tolerances) -> None:
    """Assert :func:`text_differences` is empty; ``what`` names the files in the message."""
    diffs = text_differences(expected, actual, **tolerances)
    assert not diffs, f"{what}:\n  " + "\n  ".join(diffs)
