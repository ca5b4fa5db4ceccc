"""Command and load profiles: the signals a test bench plays into the actuator.

A profile is written as one or more terms joined by ``+``, each ``KIND:ARGS[@T]`` with
``T`` the start time [s] (default 0) and the term 0 before it:

- ``const:VALUE`` -- VALUE from T on;
- ``step:AMP`` -- AMP from T on (the same as const, named for commands);
- ``ramp:RATE`` -- RATE*(t - T) from T on (RATE per second);
- ``sine:AMP,FREQ`` -- AMP*sin(2*pi*FREQ*(t - T)) from T on, FREQ in Hz.

Values are SI (rad for angles, N*m for torques); a value may carry a ``deg`` suffix,
converted to rad (``step:20deg``, ``ramp:5deg``). Example, the paper's load:
``sine:10,2@0.5``.
"""

import math
from typing import Iterable, Tuple, Union

__all__ = ['parse_number', 'Profile', 'ProfileError', 'parse_profile']

_ARITY = {'const': 1, 'step': 1, 'ramp': 1, 'sine': 2}


class ProfileError(ValueError):
    """A profile text that cannot be read; the message says which part and why."""


def parse_number(text: str, spec: str, allow_deg: bool) -> float:
    """Return the finite number ``text`` (with ``allow_deg``, ``deg`` suffix: in rad).

    :raises ProfileError: not a finite number (or a ``deg`` not allowed), naming ``spec``.
    """
    text = text.strip()
    scale = 1.0
    if text.endswith('deg'):
        if not allow_deg:
            raise ProfileError(f'{spec!r}: a frequency or start time cannot carry deg')
        text, scale = text[:-3], math.pi / 180.0
    try:
        value = float(text) * scale
    except ValueError:
        raise ProfileError(f'{spec!r}: {text!r} is not a number') from None
    if not math.isfinite(value):
        raise ProfileError(f'{spec!r}: {text!r} is not finite')
    return value


class Profile:
    """A sum of profile terms; call ``value(t)`` for the signal at time t [s]."""

    def __init__(self, terms: Iterable[Tuple[str, Tuple[float, ...], float]]) -> None:
        """Build from ``terms``: tuples ``(kind, arguments, start_s)``."""
        self.terms = tuple(terms)

    def value(self, t: float) -> float:
        """Return the signal at time ``t`` [s]."""
        total = 0.0
        for kind, args, start in self.terms:
            if t < start:
                continue
            if kind == 'ramp':
                total += args[0] * (t - start)
            elif kind == 'sine':
                total += args[0] * math.sin(2.0 * math.pi * args[1] * (t - start))
            else:
                total += args[0]
        return total

    def __str__(self) -> str:
        """Return the canonical text, SI values (rad), that ``parse_profile`` reads back."""
        return '+'.join(
            f'{kind}:{",".join(repr(a) for a in args)}@{start!r}'
            for kind, args, start in self.terms) or 'const:0.0@0.0'

    def __repr__(self) -> str:
        """Show the canonical text."""
        return f'Profile({str(self)!r})'

    def __eq__(self, other: object) -> bool:
        """Profiles are equal when their terms are."""
        return isinstance(other, Profile) and self.terms == other.terms


def parse_profile(spec: Union[str, int, float]) -> Profile:
    """Return the ``Profile`` that text ``spec`` describes; raise ``ProfileError``."""
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        spec = f'const:{spec}'
    if not isinstance(spec, str) or not spec.strip():
        raise ProfileError(f'{spec!r}: a profile is text such as step:20deg@0 or sine:10,2@0.5')
    terms = []
    for term in spec.split('+'):
        kind, sep, rest = term.strip().partition(':')
        if not sep or kind not in _ARITY:
            raise ProfileError(
                f'{term.strip()!r}: expected KIND:ARGS[@T] with KIND one of '
                f'{", ".join(_ARITY)}')
        body, at, start_text = rest.partition('@')
        start = parse_number(start_text, term, allow_deg=False) if at else 0.0
        parts = body.split(',')
        if len(parts) != _ARITY[kind]:
            raise ProfileError(
                f'{term.strip()!r}: {kind} takes {_ARITY[kind]} value(s), got {len(parts)}')
        args = [parse_number(parts[0], term, allow_deg=True)]
        if kind == 'sine':
            args.append(parse_number(parts[1], term, allow_deg=False))
            if args[1] < 0.0:
                raise ProfileError(f'{term.strip()!r}: the frequency must be >= 0 Hz')
        if start < 0.0:
            raise ProfileError(f'{term.strip()!r}: the start time must be >= 0 s')
        terms.append((kind, tuple(args), start))
    return Profile(terms)
