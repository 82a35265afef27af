"""The grammar of a sentence and the parser that turns one into typed commands.

A sentence is a sequence of tokens bracketed by ``start`` and ``go``, with statements joined by
``and`` and numbers spelled with digit tokens, as in RoboChat (Dudek, Sattar and Xu, "A visual
language for robot control and programming: a human-interface study", ICRA 2007). Its statements
fall in the paper's three classes of utterance (§4): imperative commands, numeric parameters and
extended programming (macros and repetition). The grammar, in EBNF (``{ x }`` is zero or more,
``[ x ]`` optional; :data:`GRAMMAR`)::

    sentence   = "start" , statement , { "and" , statement } , "go" ;
    statement  = record | step ;
    record     = "record" , macro , step , { "and" , step } , "end" ;
    step       = action , [ "repeat" , integer ] ;
    action     = imperative | setting | "execute" , macro ;
    imperative = "stop" | "surface" | "take_picture" | "forward" | "backward" | "turn_left"
               | "turn_right" | "ascend" | "descend" | "hover" | "follow_me" ;
    setting    = "set" , settable , number
               | ( "increase" | "decrease" ) , scalable , number , "percent"
               | ( "double" | "halve" ) , scalable
               | "goto" , "depth" , number ;
    settable   = "velocity" | "gains" | "heading" | "distance" ;
    scalable   = "velocity" | "gains" | "distance" ;
    number     = integer , [ "point" , integer ] ;
    integer    = digit , { digit } ;
    digit      = "0" | "1" | "2" | "3" | "4" | "5" | "6" | "7" | "8" | "9" ;
    macro      = "macro_1" | "macro_2" | "macro_3" | "macro_4" | "macro_5" | "macro_6" | "macro_7"
               | "macro_8" ;

Meaning and the rules the EBNF does not show:

* ``set P N`` is ``SetParameter(P, N)`` with ``N`` in the spoken unit and range of
  ``PARAMETERS[P]`` (stored in SI: the heading in degrees becomes radians); ``double P`` and
  ``halve P`` are ``ScaleParameter(P, 2)`` and ``(P, 0.5)``; ``increase P N percent`` is
  ``ScaleParameter(P, 1 + N/100)`` and ``decrease`` ``1 - N/100``, with ``N > 0`` and the factor
  in ``SCALE_RANGE``; ``goto depth N`` is ``GoToDepth(N)``.
* ``repeat K`` repeats the one action just before it, ``K`` times (``REPEAT_RANGE``, a whole
  number): ``forward repeat 3`` is ``Repeat(3, (Imperative("forward"),))``. To repeat several
  actions, record them as a macro and repeat ``execute macro_N``.
* ``record macro_N … end`` is ``RecordMacro(N, steps)``: it stores the steps, it runs nothing.
  ``execute macro_N`` is ``ExecuteMacro(N)``; the interpreter expands it, and a macro executed
  before it was ever recorded rejects the sentence.
* A sentence holds at most ``MAX_SENTENCE_TOKENS`` tokens. ``cancel`` is in no sentence: shown
  inside one, it discards it.

A sentence outside the grammar is rejected whole (:class:`ParseError` says why and where): the
parser returns all of a sentence's commands or none of them.
"""
from __future__ import annotations

from collections.abc import Sequence

from hri_sim.language.program import (
    IMPERATIVES, PARAMETERS, REPEAT_RANGE, SCALE_RANGE, Command, ExecuteMacro, GoToDepth,
    Imperative, RecordMacro, Repeat, ScaleParameter, SetParameter,
)
from hri_sim.language.tokens import TOKENS, Token, is_token, token_by_name

__all__ = ["GRAMMAR", "MAX_SENTENCE_TOKENS", "ParseError", "Parser", "parse_sentence"]

#: Longest sentence accepted, in tokens (a bound on what a diver shows, and on memory).
MAX_SENTENCE_TOKENS = 64

_DIGITS = tuple(str(d) for d in range(10))
_MACROS = tuple(t.name for t in TOKENS if t.name.startswith("macro_"))
_SETTABLE = tuple(p.name for p in PARAMETERS.values() if "set" in p.verbs)
_SCALABLE = tuple(p.name for p in PARAMETERS.values() if "scale" in p.verbs)
_SETTING_VERBS = ("set", "increase", "decrease", "double", "halve", "goto")
_VERB_WORDS = {"set": "'set'", "scale": "'double', 'halve', 'increase', 'decrease'", "goto": "'goto'"}


_RHS = 13     # column where a rule's right-hand side starts: ``name       = ``
_WIDTH = 96   # wrap alternatives before this column


def _alternatives(names: Sequence[str]) -> str:
    """``"a" | "b" | … ;`` wrapped at ``_WIDTH``, continuation lines starting with ``|`` under ``=``."""
    lines = [f'"{names[0]}"']
    for name in names[1:]:
        item = f'| "{name}"'
        if _RHS + len(lines[-1]) + 1 + len(item) > _WIDTH:
            lines.append(item)
        else:
            lines[-1] += " " + item
    return ("\n" + " " * (_RHS - 2)).join(lines) + " ;"


def _grammar() -> str:
    def rule(name: str, rhs: str) -> str:
        return f"{name:<{_RHS - 3}} = {rhs}"

    more = " " * (_RHS - 2)
    return "\n".join([
        rule("sentence", '"start" , statement , { "and" , statement } , "go" ;'),
        rule("statement", "record | step ;"),
        rule("record", '"record" , macro , step , { "and" , step } , "end" ;'),
        rule("step", 'action , [ "repeat" , integer ] ;'),
        rule("action", 'imperative | setting | "execute" , macro ;'),
        rule("imperative", _alternatives(IMPERATIVES)),
        rule("setting", '"set" , settable , number'),
        more + '| ( "increase" | "decrease" ) , scalable , number , "percent"',
        more + '| ( "double" | "halve" ) , scalable',
        more + '| "goto" , "depth" , number ;',
        rule("settable", _alternatives(_SETTABLE)),
        rule("scalable", _alternatives(_SCALABLE)),
        rule("number", 'integer , [ "point" , integer ] ;'),
        rule("integer", "digit , { digit } ;"),
        rule("digit", _alternatives(_DIGITS)),
        rule("macro", _alternatives(_MACROS)),
    ])


#: The grammar in EBNF, generated from the vocabulary (the module docstring and README show it).
GRAMMAR = _grammar()


class ParseError(ValueError):
    """A sentence the language rejects, and why.

    Attributes
    ----------
    reason : str
        What is wrong, in words a diver's supervisor can act on.
    position : int or None
        Index of the offending token, ``len(tokens)`` if the sentence stopped short, ``None`` if
        the fault is not one token's (e.g. a macro never recorded).
    incomplete : bool
        True if the tokens are a correct beginning of a sentence that has not ended yet: more
        tokens could still make it valid. False means no continuation can.
    """

    def __init__(self, reason: str, *, position: int | None = None, incomplete: bool = False) -> None:
        super().__init__(reason)
        self.reason = reason
        self.position = position
        self.incomplete = incomplete


def _quoted(names: Sequence[str]) -> str:
    q = [f"'{n}'" for n in names]
    return q[0] if len(q) == 1 else ", ".join(q[:-1]) + " or " + q[-1]


class _Reader:
    """Recursive descent over one sentence; each method consumes one rule of :data:`GRAMMAR`."""

    def __init__(self, tokens: tuple[Token, ...]) -> None:
        self.tokens = tokens
        self.i = 0

    # -------------------------------------------------------------- primitives
    def peek(self) -> str | None:
        return self.tokens[self.i].name if self.i < len(self.tokens) else None

    def fail(self, expected: str) -> ParseError:
        """Error at the current token: it is not ``expected`` (or the sentence stopped short)."""
        if self.i >= len(self.tokens):
            after = f" after '{self.tokens[-1].name}'" if self.tokens else ""
            return ParseError(f"sentence stops{after}: expected {expected}",
                              position=self.i, incomplete=True)
        got = self.tokens[self.i].name
        hint = ""
        if got == "cancel":
            hint = " (the diver cancelled the sentence)"
        elif got == "start":
            hint = " (a new sentence was started before 'go')"
        return ParseError(f"token {self.i} is '{got}': expected {expected}{hint}", position=self.i)

    def take(self, names: Sequence[str], what: str | None = None) -> str:
        name = self.peek()
        if name not in names:
            raise self.fail(what or _quoted(names))
        self.i += 1
        return name

    # -------------------------------------------------------------- rules
    def sentence(self) -> tuple[Command, ...]:
        self.take(["start"], "'start' to begin the sentence")
        commands = [self.statement()]
        while self.take(["and", "go"]) == "and":
            commands.append(self.statement())
        if self.i < len(self.tokens):
            raise self.fail("nothing after 'go'")
        return tuple(commands)

    def statement(self) -> Command:
        return self.record() if self.peek() == "record" else self.step()

    def record(self) -> RecordMacro:
        self.take(["record"])
        macro = self.macro()
        steps = [self.step(in_record=True)]
        while self.take(["and", "end"], "'and' or 'end' (a macro is closed by 'end')") == "and":
            steps.append(self.step(in_record=True))
        return RecordMacro(macro, tuple(steps))

    def step(self, *, in_record: bool = False) -> Command:
        action = self.action(in_record=in_record)
        if self.peek() != "repeat":
            return action
        self.i += 1
        start = self.i
        times = self.integer()
        if self.peek() == "point":
            raise ParseError(f"token {self.i}: a repeat count is a whole number", position=self.i)
        lo, hi = REPEAT_RANGE
        if not lo <= times <= hi:
            raise ParseError(f"token {start}: repeat count must be in [{lo}, {hi}], got {times}",
                             position=start)
        return Repeat(times, (action,))

    def action(self, *, in_record: bool) -> Command:
        name = self.peek()
        if name in IMPERATIVES:
            self.i += 1
            return Imperative(name)
        if name in _SETTING_VERBS:
            return self.setting()
        if name == "execute":
            self.i += 1
            return ExecuteMacro(self.macro())
        if name == "record" and in_record:
            raise ParseError(f"token {self.i}: 'record' inside a macro being recorded (macros do not nest)",
                             position=self.i)
        if name == "end" and not in_record:
            raise ParseError(f"token {self.i}: 'end' closes a macro, but no 'record' is open", position=self.i)
        raise self.fail("a command (an imperative, a setting such as 'set', or 'execute')")

    def setting(self) -> Command:
        verb = self.take(_SETTING_VERBS)
        if verb == "goto":
            self.take(["depth"], "'depth' ('goto depth N')")
            return GoToDepth(self.spoken_value("depth"))
        if verb == "set":
            name = self.parameter(_SETTABLE, verb)
            return SetParameter(name, PARAMETERS[name].to_si * self.spoken_value(name))
        name = self.parameter(_SCALABLE, verb)
        if verb in ("double", "halve"):
            return ScaleParameter(name, 2.0 if verb == "double" else 0.5)
        start = self.i
        percent = self.number()
        self.take(["percent"], f"'percent' ('{verb} {name} N percent')")
        # Rounded so that "decrease … 9 0 percent" is the factor 0.1 itself, not 0.0999….
        factor = round(1 + percent / 100 if verb == "increase" else 1 - percent / 100, 12)
        lo, hi = SCALE_RANGE
        if not (percent > 0 and lo <= factor <= hi):
            top = (hi - 1) * 100 if verb == "increase" else (1 - lo) * 100
            raise ParseError(f"token {start}: {verb} {name} by a percentage in (0, {top:g}], "
                             f"got {percent:g}", position=start)
        return ScaleParameter(name, factor)

    def parameter(self, allowed: Sequence[str], verb: str) -> str:
        name = self.peek()
        if name in PARAMETERS and name not in allowed:
            said = " or ".join(_VERB_WORDS[v] for v in PARAMETERS[name].verbs)
            raise ParseError(f"token {self.i}: '{verb}' does not apply to {name} (it takes {said})",
                             position=self.i)
        return self.take(allowed, f"a parameter ({_quoted(allowed)}) after '{verb}'")

    def spoken_value(self, name: str) -> float:
        start = self.i
        value = self.number()
        param = PARAMETERS[name]
        if not param.minimum <= value <= param.maximum:
            raise ParseError(f"token {start}: {name} must be in {param.spoken_range}, got {value:g}",
                             position=start)
        return value

    def number(self) -> float:
        whole = self.digits()
        if self.peek() != "point":
            return float(whole)
        self.i += 1
        return float(f"{whole}.{self.digits()}")

    def integer(self) -> int:
        return int(self.digits())

    def digits(self) -> str:
        out = self.take(_DIGITS, "a digit")
        while self.peek() in _DIGITS:
            out += self.tokens[self.i].name
            self.i += 1
        if self.i >= len(self.tokens):
            # The number may go on: judging its range now would reject "0" on the way to "0 point 5".
            raise self.fail("more digits, 'point' or the rest of the sentence")
        return out

    def macro(self) -> int:
        name = self.take(_MACROS, "a macro number ('macro_1' … 'macro_8')")
        return int(name.removeprefix("macro_"))


class Parser:
    """Parser of whole sentences (``start`` … ``go``) into typed commands.

    Parameters
    ----------
    max_tokens : int, keyword-only
        Longest sentence accepted, in tokens.
    """

    def __init__(self, *, max_tokens: int = MAX_SENTENCE_TOKENS) -> None:
        if isinstance(max_tokens, bool) or not isinstance(max_tokens, int) or max_tokens < 3:
            raise ValueError(f"max_tokens must be an int >= 3 (start, a command, go), got {max_tokens!r}")
        self.max_tokens = max_tokens

    def parse(self, tokens: Sequence[Token | str]) -> tuple[Command, ...]:
        """Commands of the sentence ``tokens`` (Tokens or token names, ``start`` to ``go``).

        Returns
        -------
        tuple of Command
            One per statement, in order: Imperative, SetParameter, ScaleParameter, GoToDepth,
            Repeat, RecordMacro or ExecuteMacro.

        Raises
        ------
        ParseError
            If the tokens are not one sentence of the grammar (including unknown token names);
            ``incomplete`` tells a sentence that merely has not ended yet.
        """
        if isinstance(tokens, str):
            raise ParseError(f"tokens must be a sequence of tokens or names, got the string {tokens!r}")
        if not isinstance(tokens, Sequence):
            raise ParseError(f"tokens must be a sequence of tokens or names, got {type(tokens).__name__}")
        resolved = []
        for i, t in enumerate(tokens):
            if isinstance(t, Token):
                if not is_token(t):
                    raise ParseError(f"token {i}: {t!r} is not a token of the language", position=i)
                resolved.append(t)
                continue
            try:
                resolved.append(token_by_name(t))
            except ValueError as exc:
                raise ParseError(f"token {i}: {exc}", position=i) from None
        if len(resolved) > self.max_tokens:
            raise ParseError(f"sentence is {len(resolved)} tokens long; at most {self.max_tokens} are accepted",
                             position=self.max_tokens)
        try:
            return _Reader(tuple(resolved)).sentence()
        except ParseError as exc:
            if exc.incomplete and len(resolved) >= self.max_tokens:
                # It could go on, but not within the limit: no sentence begins this way.
                raise ParseError(f"sentence is {len(resolved)} tokens long without 'go'; at most "
                                 f"{self.max_tokens} are accepted", position=self.max_tokens - 1) from None
            raise


def parse_sentence(names: Sequence[str]) -> tuple[Command, ...]:
    """Commands of a sentence given by token names, e.g. ``["start", "forward", "go"]``.

    >>> parse_sentence(["start", "forward", "and", "set", "velocity", "0", "point", "5", "go"])
    (Imperative(name='forward'), SetParameter(name='velocity', value=0.5))

    Raises
    ------
    ParseError
        If the names are not one sentence of the grammar.
    """
    return Parser().parse(names)
