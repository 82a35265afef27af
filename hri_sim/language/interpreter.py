"""The interpreter: assembles the stream of accepted tokens into sentences and programs.

Perception hands over each card the diver shows once, as a token with the time it was accepted
(:meth:`Interpreter.feed`). The interpreter collects the tokens of a sentence from ``start`` to
``go`` and, at ``go``, either accepts it, with the program the controller runs
(:class:`SentenceAccepted`), or rejects it whole with the reason (:class:`SentenceRejected`).
It rejects as soon as the tokens so far can begin no valid sentence (a number is judged once
it is complete), so the robot can tell the diver at the first wrong card. ``cancel`` discards
the sentence, a new ``start`` discards it and begins again, and a sentence with no new token for
more than ``timeout`` seconds is discarded as timed out.
Tokens shown outside a sentence are ignored, with a :class:`TokenIgnored` event saying so.
Macros recorded by accepted sentences are kept here and expanded into the programs it emits.
"""
from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from hri_sim._checks import check_time
from hri_sim.language.parser import ParseError, Parser
from hri_sim.language.program import MAX_PROGRAM_COMMANDS, Command, ExecuteMacro, RecordMacro, Repeat, program_length
from hri_sim.language.tokens import Token, is_token, token_by_name

__all__ = ["DEFAULT_TIMEOUT", "Event", "Interpreter", "SentenceAccepted", "SentenceRejected",
           "TokenIgnored", "expand_macros"]

#: Seconds without a new token after which an open sentence is discarded.
DEFAULT_TIMEOUT = 20.0


@dataclass(frozen=True)
class SentenceAccepted:
    """A sentence was accepted.

    Attributes
    ----------
    commands : tuple of Command
        The program for the controller, in order: Imperative, SetParameter, ScaleParameter,
        GoToDepth and Repeat only; executed macros are expanded and recordings removed (a sentence
        that only records a macro has an empty program).
    t : float
        Time of its ``go`` token, seconds.
    parsed : tuple of Command
        The sentence's statements as parsed (with RecordMacro and ExecuteMacro).
    tokens : tuple of Token
        The sentence, ``start`` to ``go``.
    """

    commands: tuple
    t: float
    parsed: tuple = ()
    tokens: tuple[Token, ...] = ()


@dataclass(frozen=True)
class SentenceRejected:
    """A sentence was discarded whole; nothing of it runs.

    Attributes
    ----------
    reason : str
        Why: where it left the grammar, a number out of range, an unrecorded macro, "cancelled",
        "timed out", …
    tokens : tuple of Token
        The tokens of the discarded sentence, up to and including the one that decided it.
    t : float
        When it was discarded, seconds (for a timeout: the moment the timeout elapsed).
    """

    reason: str
    tokens: tuple[Token, ...]
    t: float


@dataclass(frozen=True)
class TokenIgnored:
    """A token arrived outside any sentence and was ignored."""

    token: Token
    reason: str
    t: float


#: What :meth:`Interpreter.feed` and :meth:`Interpreter.poll` report.
Event = SentenceAccepted | SentenceRejected | TokenIgnored


def expand_macros(commands, macros: Mapping[int, tuple]) -> tuple[tuple, dict[int, tuple]]:
    """Program and macro table after running a sentence's ``commands`` in order.

    ``RecordMacro`` stores its steps, themselves expanded, so a macro holds what its macros held
    when it was recorded; ``ExecuteMacro`` is replaced by the macro's commands, also inside
    ``Repeat``. ``macros`` is not modified.

    Returns
    -------
    program : tuple of Command
        Imperative, SetParameter, ScaleParameter, GoToDepth and Repeat only.
    macros : dict of int to tuple of Command
        The macro table afterwards.

    Raises
    ------
    ParseError
        If a macro is executed that has not been recorded, or the program or a recorded macro
        would run more than :data:`~hri_sim.language.program.MAX_PROGRAM_COMMANDS` commands
        with its repeats unrolled.
    """
    table = dict(macros)
    program: list[Command] = []
    for command in commands:
        if isinstance(command, RecordMacro):
            table[command.id] = _expand(command.commands, table)
            _check_length(table[command.id], f"macro {command.id} would hold")
        else:
            program.extend(_expand((command,), table))
            _check_length(program, "the sentence would run")
    return tuple(program), table


def _check_length(commands, what: str) -> None:
    n = program_length(commands)
    if n > MAX_PROGRAM_COMMANDS:
        raise ParseError(f"{what} {n} commands with its repeats unrolled; at most {MAX_PROGRAM_COMMANDS}")


def _not_recorded(macro_id: int, table: Mapping[int, tuple]) -> str:
    """Why a sentence that executes macro ``macro_id``, not in ``table``, is rejected."""
    return f"macro {macro_id} has not been recorded (recorded: {', '.join(map(str, sorted(table))) or 'none yet'})"


def _expand(steps, table: Mapping[int, tuple]) -> tuple:
    out: list[Command] = []
    for step in steps:
        if isinstance(step, ExecuteMacro):
            if step.id not in table:
                raise ParseError(_not_recorded(step.id, table))
            out.extend(table[step.id])
        elif isinstance(step, Repeat):
            out.append(Repeat(step.times, _expand(step.commands, table)))
        elif isinstance(step, RecordMacro):
            raise ParseError("a macro cannot be recorded inside another")
        else:
            out.append(step)
    return tuple(out)


class Interpreter:
    """Sentence assembler and macro store: consumes tokens one at a time, emits events.

    Parameters
    ----------
    timeout : float, keyword-only
        Seconds without a new token after which an open sentence is rejected as timed out.
    parser : Parser or None, keyword-only
        The parser to use (``None``: ``Parser()``).

    Examples
    --------
    >>> it = Interpreter()
    >>> it.feed("start", 0.0), it.feed("forward", 1.5)
    ([], [])
    >>> [accepted] = it.feed("go", 3.0)
    >>> accepted.commands, accepted.t
    ((Imperative(name='forward'),), 3.0)
    """

    def __init__(self, *, timeout: float = DEFAULT_TIMEOUT, parser: Parser | None = None) -> None:
        if isinstance(timeout, bool) or not isinstance(timeout, numbers.Real) or not 0 < timeout < math.inf:
            raise ValueError(f"timeout must be a positive finite number of seconds, got {timeout!r}")
        if parser is not None and not isinstance(parser, Parser):
            raise ValueError(f"parser must be a Parser or None, got {type(parser).__name__}")
        self.timeout = float(timeout)
        self.parser = parser or Parser()
        self._macros: dict[int, tuple] = {}
        self._pending: list[Token] = []
        self._last_t: float | None = None   # time of the newest token of the open sentence
        self._now = -math.inf              # newest time seen, to refuse time going backwards

    # ------------------------------------------------------------------ state
    @property
    def macros(self) -> Mapping[int, tuple]:
        """Recorded macros: id to its (expanded) commands. Read-only view."""
        return MappingProxyType(self._macros)

    @property
    def in_sentence(self) -> bool:
        """True while a sentence is open (``start`` seen, not yet accepted or rejected)."""
        return bool(self._pending)

    @property
    def pending(self) -> tuple[Token, ...]:
        """Tokens of the open sentence so far (empty if none is open)."""
        return tuple(self._pending)

    def reset(self) -> None:
        """Drop the open sentence (without an event) and forget every macro."""
        self._pending.clear()
        self._macros.clear()
        self._last_t = None

    # ------------------------------------------------------------------ input
    def _unrecorded_macro(self) -> str | None:
        """The reason to reject where the open sentence has just named, after ``execute``, a macro
        that is neither recorded nor recorded earlier in this sentence (``record``, its name, and
        the recording's ``end``); else None."""
        p = self._pending
        if len(p) < 2 or p[-2].name != "execute" or not p[-1].name.startswith("macro_"):
            return None
        k = int(p[-1].name.split("_", 1)[1])
        names = [tok.name for tok in p[:-2]]
        # Recorded earlier in this sentence: a ``record`` of it whose recording has ended (a macro
        # executed inside its own recording is not recorded yet, and is rejected at go).
        recorded = any(a == "record" and b == p[-1].name and "end" in names[i + 2:]
                       for i, (a, b) in enumerate(zip(names, names[1:])))
        if k in self._macros or recorded:
            return None
        return _not_recorded(k, self._macros)

    def poll(self, t: float) -> list[Event]:
        """Events due at time ``t`` (s) without a new token: the open sentence's timeout."""
        self._advance(t)
        if self._pending and t - self._last_t > self.timeout:
            return [self._reject(f"timed out: no token for more than {self.timeout:g} s",
                                 self._last_t + self.timeout)]
        return []

    def feed(self, token: Token | str, t: float) -> list[Event]:
        """Take one accepted token (a Token or its name) shown at time ``t`` (s).

        Returns
        -------
        list of Event
            In order: a timeout of the previous sentence if one was due, then what this token
            decided (usually nothing: the sentence goes on).

        Raises
        ------
        ValueError
            If ``token`` is not a token (or a token name) or ``t`` is earlier than a time
            already seen.
        """
        if not isinstance(token, Token):
            token = token_by_name(token)
        elif not is_token(token):
            raise ValueError(f"token must be a token of the language (or its name), got {token!r}")
        events = self.poll(t)
        if not self._pending:
            if token.name == "start":
                self._open(token, t)
            else:
                events.append(TokenIgnored(token, f"'{token.name}' outside a sentence: 'start' begins one", t))
            return events
        if token.name == "start":
            events.append(self._reject("a new 'start' before 'go': the sentence so far is discarded", t))
            self._open(token, t)
            return events
        self._pending.append(token)
        self._last_t = t
        if token.name == "cancel":
            events.append(self._reject("cancelled by the diver", t))
            return events
        unknown = self._unrecorded_macro()
        if unknown is not None:  # no sentence that goes on from here can be valid: said now, not at go
            events.append(self._reject(unknown, t))
            return events
        try:
            parsed = self.parser.parse(self._pending)
            program, macros = expand_macros(parsed, self._macros)
        except ParseError as exc:
            if not exc.incomplete:
                events.append(self._reject(exc.reason, t))
            return events
        # Only now, with the whole sentence valid, do its recordings take effect.
        self._macros.clear()  # in place: a view of macros taken before sees the recording
        self._macros.update(macros)
        events.append(SentenceAccepted(program, t, parsed, tuple(self._pending)))
        self._pending.clear()
        return events

    # ------------------------------------------------------------------ helpers
    def _advance(self, t: float) -> None:
        t = check_time(t)
        if t < self._now:
            raise ValueError(f"t must not decrease: got {t:g} s after {self._now:g} s")
        self._now = t

    def _open(self, token: Token, t: float) -> None:
        self._pending = [token]
        self._last_t = t

    def _reject(self, reason: str, t: float) -> SentenceRejected:
        event = SentenceRejected(reason, tuple(self._pending), t)
        self._pending.clear()
        return event
