"""The vocabulary of the gesture language and how each token is written as a tag value.

Every card the diver shows carries one token. A Fourier tag loses its *low-order* bits first as it
gets smaller or blurrier, so the layout puts what the robot needs soonest in the *high-order* bits:

* the two most significant bits are the token's class (:class:`TokenClass`), so a card too far away
  to read completely already says whether it shows sentence structure, an imperative command, a
  number or parameter, or a programming keyword (:func:`class_of_prefix`);
* the next ``TokenClass.index_bits`` bits are the token's index within its class;
* the remaining low-order bits are always 0. Values with any of them set are assigned to no
  token, so two tokens of one class differ within their first ``2 + index_bits`` bits and never
  only in the bits that are the first to be lost or misread; a full reading with a stray low bit
  maps to no token instead of a wrong one. Value 0, the plain disc, is unassigned too.

The layout is a function of the family's ``payload_bits`` (at least ``2 + 5 = 7``; the default
family has 8). The vocabulary is fixed here in :data:`TOKENS`; the index of a token is its
position among the tokens of its class, so printed cards keep their values as long as tokens are
only ever appended. The README's token table is :func:`token_table_markdown`.
"""
from __future__ import annotations

import enum
import functools
from dataclasses import dataclass

from hri_sim.tags.family import DEFAULT_FAMILY, TagFamily

__all__ = [
    "CLASS_BITS", "Token", "TokenClass", "TOKENS", "is_token", "token_by_name", "token_for_value", "value_of",
    "class_of_prefix", "tokens_matching_prefix", "bits_to_identify", "tokens_from_names",
    "token_table_markdown",
]

#: Most significant payload bits that name a token's class.
CLASS_BITS = 2


class TokenClass(enum.Enum):
    """Class of a token: its code is the top :data:`CLASS_BITS` bits of the tag value.

    ``index_bits`` is the width of the index field, i.e. room for ``2 ** index_bits`` tokens.
    """

    STRUCTURE = (0b00, 3)    # start, go, and, cancel: how sentences are delimited
    IMPERATIVE = (0b01, 4)   # simple imperative commands (paper §4, class 1)
    NUMERIC = (0b10, 5)      # digits, point, percent, parameter names and operators (class 2)
    PROGRAMMING = (0b11, 4)  # record, end, execute, repeat, macro ids (class 3)

    def __init__(self, code: int, index_bits: int) -> None:
        self.code = code
        self.index_bits = index_bits

    @property
    def prefix(self) -> str:
        """The class code as an MSB-first bit string, e.g. ``"10"``."""
        return format(self.code, f"0{CLASS_BITS}b")


@dataclass(frozen=True)
class Token:
    """One word of the language, shown on one card.

    Attributes
    ----------
    name : str
        What scenario files and people call it (``"forward"``, ``"7"``, ``"macro_2"``).
    cls : TokenClass
        Its class; the top bits of its tag value.
    index : int
        Its position among the tokens of its class; the index field of its tag value.
    meaning : str
        What it says, for tables and printed cards.
    """

    name: str
    cls: TokenClass
    index: int
    meaning: str

    def __str__(self) -> str:
        return self.name


def _vocabulary() -> tuple[Token, ...]:
    spec = {
        TokenClass.STRUCTURE: [
            # Value 0 is a disc with no harmonic at all, the pattern a stray ring-shaped object
            # most easily mimics: it is left unassigned.
            (None, "unassigned"),
            ("start", "begin a sentence"),
            ("go", "end the sentence and carry it out"),
            ("and", "separate two statements"),
            ("cancel", "discard the sentence being shown"),
        ],
        TokenClass.IMPERATIVE: [
            ("stop", "stop all motion"),
            ("surface", "surface now"),
            ("take_picture", "take a picture"),
            ("forward", "swim forward"),
            ("backward", "swim backward"),
            ("turn_left", "turn left"),
            ("turn_right", "turn right"),
            ("ascend", "rise"),
            ("descend", "sink"),
            ("hover", "hold position"),
            ("follow_me", "follow the diver"),
        ],
        TokenClass.NUMERIC: [
            *[(str(d), f"digit {d}") for d in range(10)],
            ("point", "decimal point"),
            ("percent", "the number before is a percentage"),
            ("set", "set a parameter to a number"),
            ("increase", "increase a parameter by a percentage"),
            ("decrease", "decrease a parameter by a percentage"),
            ("double", "double a parameter"),
            ("halve", "halve a parameter"),
            ("goto", "go to (a depth)"),
            ("velocity", "parameter: cruise speed"),
            ("gains", "parameter: controller gain scale"),
            ("heading", "parameter: compass heading"),
            ("distance", "parameter: following distance"),
            ("depth", "parameter: depth below the surface"),
        ],
        TokenClass.PROGRAMMING: [
            ("record", "record the following statements as a macro"),
            ("end", "end of the macro being recorded"),
            ("execute", "run a recorded macro"),
            ("repeat", "repeat the statement before"),
            *[(f"macro_{k}", f"macro number {k}") for k in range(1, 9)],
        ],
    }
    tokens = []
    for cls, entries in spec.items():
        if len(entries) > 1 << cls.index_bits:
            raise RuntimeError(f"{cls.name} has {len(entries)} tokens, room for {1 << cls.index_bits}")
        tokens += [Token(name, cls, i, meaning) for i, (name, meaning) in enumerate(entries) if name]
    return tuple(tokens)


#: Every token of the language, grouped by class, in index order.
TOKENS: tuple[Token, ...] = _vocabulary()

_BY_NAME = {t.name: t for t in TOKENS}
_MIN_PAYLOAD_BITS = CLASS_BITS + max(c.index_bits for c in TokenClass)


def _check_family(family: TagFamily) -> int:
    if not isinstance(family, TagFamily):
        raise ValueError(f"family must be a TagFamily, got {type(family).__name__}")
    if family.payload_bits < _MIN_PAYLOAD_BITS:
        raise ValueError(
            f"family {family.name!r} has {family.payload_bits} payload bits; the token layout needs "
            f"at least {_MIN_PAYLOAD_BITS} ({CLASS_BITS} class bits + "
            f"{_MIN_PAYLOAD_BITS - CLASS_BITS} index bits)")
    return family.payload_bits


def token_by_name(name: str) -> Token:
    """The token called ``name``.

    Raises
    ------
    ValueError
        If no token has that name; the message lists every valid name.
    """
    try:
        return _BY_NAME[name]
    except (KeyError, TypeError):
        valid = ", ".join(t.name for t in TOKENS)
        raise ValueError(f"unknown token name {name!r}; valid names are: {valid}") from None


def tokens_from_names(names) -> tuple[Token, ...]:
    """Tokens for a sequence of names, as scenario files list the diver's cards.

    Raises
    ------
    ValueError
        If ``names`` is a bare string (a likely mistake for ``[name]``) or any name is unknown
        (the message gives its position and the valid names).
    """
    if isinstance(names, str):
        raise ValueError(f"names must be a list of token names, got the string {names!r}")
    if not hasattr(names, "__iter__"):
        raise ValueError(f"names must be a list of token names, got {type(names).__name__}")
    out = []
    for i, name in enumerate(names):
        try:
            out.append(token_by_name(name))
        except ValueError as exc:
            raise ValueError(f"names[{i}]: {exc}") from None
    return tuple(out)


def is_token(token) -> bool:
    """Whether ``token`` is one of :data:`TOKENS` (a :class:`Token` made by hand with a real name
    but another class, index or meaning is not)."""
    return isinstance(token, Token) and _BY_NAME.get(token.name) == token


def _as_token(token: Token | str) -> Token:
    if not isinstance(token, Token):
        return token_by_name(token)
    if not is_token(token):
        raise ValueError(f"{token!r} is not a token of the language (see TOKENS)")
    return token


def value_of(token: Token | str, *, family: TagFamily = DEFAULT_FAMILY) -> int:
    """Tag value that shows ``token`` (a :class:`Token` or its name) in ``family``.

    >>> value_of("start"), value_of("forward"), format(value_of("go"), "08b")
    (8, 76, '00010000')
    """
    token = _as_token(token)
    n = _check_family(family)
    index_field = n - CLASS_BITS
    return (token.cls.code << index_field) | (token.index << (index_field - token.cls.index_bits))


@functools.lru_cache(maxsize=8)
def _value_table(family: TagFamily) -> dict[int, Token]:
    return {value_of(t, family=family): t for t in TOKENS}


def token_for_value(value: int, *, family: TagFamily = DEFAULT_FAMILY) -> Token | None:
    """Token shown by tag ``value``, or ``None`` if the value is assigned to no token.

    Raises
    ------
    ValueError
        If ``value`` is not a payload of ``family`` (not an int in ``[0, 2 ** payload_bits)``).
    """
    _check_family(family)
    value = family.check_value(value)
    return _value_table(family).get(value)


def class_of_prefix(bits: str, *, family: TagFamily = DEFAULT_FAMILY) -> TokenClass | None:
    """Class of the token on a card from a partial, MSB-first reading of its bits.

    Returns ``None`` if ``bits`` is shorter than :data:`CLASS_BITS`.

    >>> class_of_prefix("10"), class_of_prefix("0"), class_of_prefix("011101")
    (<TokenClass.NUMERIC: (2, 5)>, None, <TokenClass.IMPERATIVE: (1, 4)>)

    Raises
    ------
    ValueError
        If ``bits`` is not a string of 0/1 at most ``family.payload_bits`` long.
    """
    _check_prefix(bits, family)
    if len(bits) < CLASS_BITS:
        return None
    code = int(bits[:CLASS_BITS], 2)
    return next(c for c in TokenClass if c.code == code)


def tokens_matching_prefix(bits: str, *, family: TagFamily = DEFAULT_FAMILY) -> tuple[Token, ...]:
    """Every token whose tag value starts with the MSB-first bits ``bits``.

    One token left means the card is identified, provided it is a card of this language; that
    takes at most ``2 + index_bits`` bits (:func:`bits_to_identify`). An empty tuple means no token
    starts that way.
    """
    _check_prefix(bits, family)
    n = family.payload_bits
    return tuple(t for t in TOKENS if format(value_of(t, family=family), f"0{n}b").startswith(bits))


def bits_to_identify(token: Token | str, *, family: TagFamily = DEFAULT_FAMILY) -> int:
    """Fewest leading bits of ``token``'s value that no other token's value starts with."""
    token = _as_token(token)
    bits = format(value_of(token, family=family), f"0{family.payload_bits}b")
    return next(k for k in range(1, len(bits) + 1)
                if tokens_matching_prefix(bits[:k], family=family) == (token,))


def _check_prefix(bits: str, family: TagFamily) -> None:
    n = _check_family(family)
    if not isinstance(bits, str) or set(bits) - {"0", "1"} or len(bits) > n:
        raise ValueError(f"bits must be a string of at most {n} characters 0/1 (MSB first), got {bits!r}")


def token_table_markdown(*, family: TagFamily = DEFAULT_FAMILY) -> str:
    """The token table as Markdown: name, class, value, bits and meaning of every token.

    The ``bits`` column separates the class, the index and the always-zero low bits with spaces;
    ``known after`` is how many leading bits identify the card (:func:`bits_to_identify`).
    """
    n = _check_family(family)
    rows = ["| token | class | value | bits | known after | meaning |",
            "|---|---|---:|---|---:|---|"]
    for t in TOKENS:
        b = format(value_of(t, family=family), f"0{n}b")
        k = CLASS_BITS + t.cls.index_bits
        spaced = " ".join(part for part in (b[:CLASS_BITS], b[CLASS_BITS:k], b[k:]) if part)
        rows.append(f"| `{t.name}` | {t.cls.name.lower()} | {value_of(t, family=family)} "
                    f"| `{spaced}` | {bits_to_identify(t, family=family)} | {t.meaning} |")
    return "\n".join(rows)
