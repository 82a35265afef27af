"""Typed commands: what an accepted sentence asks the robot to do, as plain frozen data.

The parser (:mod:`hri_sim.language.parser`) turns a sentence into these records and the
interpreter (:mod:`hri_sim.language.interpreter`) hands the controller a program made only of
:class:`Imperative`, :class:`SetParameter`, :class:`ScaleParameter`, :class:`GoToDepth` and
:class:`Repeat` (macros already expanded). Values are SI: metres, metres per second, radians.
The parameters a diver may set, their units and their allowed ranges are :data:`PARAMETERS`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

from hri_sim._checks import is_finite_real

__all__ = [
    "IMPERATIVES", "Parameter", "PARAMETERS", "parameter_table_markdown", "SCALE_RANGE",
    "REPEAT_RANGE", "MACRO_IDS",
    "Command", "Imperative", "SetParameter", "ScaleParameter", "GoToDepth", "RecordMacro",
    "ExecuteMacro", "Repeat", "MAX_PROGRAM_COMMANDS", "program_length",
]

#: Imperative commands (paper §4, class 1); each is also the name of its token.
IMPERATIVES = ("stop", "surface", "take_picture", "forward", "backward", "turn_left", "turn_right",
               "ascend", "descend", "hover", "follow_me")

#: Allowed factor of a :class:`ScaleParameter`, inclusive: "decrease … by 90 percent" to
#: "increase … by 900 percent".
SCALE_RANGE = (0.1, 10.0)

#: Allowed count of a :class:`Repeat`, inclusive.
REPEAT_RANGE = (1, 99)

#: Macro numbers, one ``macro_N`` token each.
MACRO_IDS = tuple(range(1, 9))


@dataclass(frozen=True)
class Parameter:
    """A robot parameter the diver can change with a number.

    Attributes
    ----------
    name : str
        Name of the parameter and of its token.
    unit : str
        SI unit of the value in commands (``"m/s"``, ``"rad"``, ``"1"`` for a plain factor).
    spoken_unit : str
        Unit of the number the diver shows (degrees for the heading).
    minimum, maximum : float
        Allowed range of the spoken number, inclusive.
    to_si : float
        Factor from the spoken unit to ``unit``.
    verbs : tuple of str
        Operators the parameter takes: ``"set"`` (set to a number), ``"scale"`` (double, halve,
        increase/decrease by a percentage), ``"goto"`` (go to a depth).
    description : str
        What the controller does with it.
    """

    name: str
    unit: str
    spoken_unit: str
    minimum: float
    maximum: float
    to_si: float
    verbs: tuple[str, ...]
    description: str

    @property
    def spoken_range(self) -> str:
        """The allowed range of the spoken number, with its unit: ``"[0, 2] m/s"``, ``"[0.1, 5]"``
        for a plain factor (whose unit ``"1"`` is not written)."""
        unit = "" if self.spoken_unit == "1" else f" {self.spoken_unit}"
        return f"[{self.minimum:g}, {self.maximum:g}]{unit}"

    def check(self, spoken: float) -> float:
        """Value in SI of the spoken number ``spoken``; ValueError naming the range if outside it."""
        if not self.minimum <= spoken <= self.maximum:
            raise ValueError(f"{self.name} must be in {self.spoken_range}, got {spoken:g}")
        return spoken * self.to_si

    def clip(self, value: float) -> float:
        """``value`` (SI) clipped to the allowed range: what an executor does after scaling."""
        return min(max(value, self.minimum * self.to_si), self.maximum * self.to_si)


#: The parameters of the language, by name.
PARAMETERS = MappingProxyType({p.name: p for p in (
    Parameter("velocity", "m/s", "m/s", 0.0, 2.0, 1.0, ("set", "scale"),
              "cruise speed for forward, backward and follow_me (the robot's thrust reaches 0.62 m/s in surge: "
              "a faster setting swims at that, and nothing says so)"),
    Parameter("gains", "1", "1", 0.1, 5.0, 1.0, ("set", "scale"),
              "factor on every controller gain; 1 is the tuned controller"),
    Parameter("heading", "rad", "deg", 0.0, 360.0, math.pi / 180.0, ("set",),
              "yaw to turn to: about the world z axis, counter-clockwise from +x (once there, station keeping "
              "faces the card again)"),
    Parameter("distance", "m", "m", 0.5, 10.0, 1.0, ("set", "scale"),
              "distance kept from the diver by follow_me"),
    Parameter("depth", "m", "m", 0.0, 40.0, 1.0, ("goto",),
              "depth below the surface to go to and hold"),
)})


def parameter_table_markdown() -> str:
    """:data:`PARAMETERS` as a Markdown table (the README shows it)."""
    verbs = {"set": "set", "scale": "double, halve, increase, decrease", "goto": "goto"}
    rows = ["| parameter | diver says | in commands | range | operators | meaning |",
            "|---|---|---|---|---|---|"]
    for p in PARAMETERS.values():
        rows.append(f"| `{p.name}` | {p.spoken_unit} | {p.unit} | {p.minimum:g} to {p.maximum:g} "
                    f"| {', '.join(verbs[v] for v in p.verbs)} | {p.description} |")
    return "\n".join(rows)


def _check_number(name: str, value) -> float:
    if not is_finite_real(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _check_parameter(name: str, verb: str) -> Parameter:
    if name not in PARAMETERS:
        raise ValueError(f"unknown parameter {name!r}; parameters are: {', '.join(PARAMETERS)}")
    param = PARAMETERS[name]
    if verb not in param.verbs:
        raise ValueError(f"parameter {name!r} cannot be used with {verb!r} "
                         f"(it takes: {', '.join(param.verbs)})")
    return param


def _check_macro(macro_id) -> int:
    if isinstance(macro_id, bool) or not isinstance(macro_id, int) or macro_id not in MACRO_IDS:
        raise ValueError(f"macro id must be one of {MACRO_IDS}, got {macro_id!r}")
    return macro_id


def _check_commands(commands, allowed: tuple[type, ...], owner: str) -> tuple:
    commands = tuple(commands)
    if not commands:
        raise ValueError(f"{owner}: commands must not be empty")
    for c in commands:
        if not isinstance(c, allowed):
            raise ValueError(f"{owner}: commands may hold {', '.join(a.__name__ for a in allowed)}, "
                             f"got {c!r}")
    return commands


@dataclass(frozen=True)
class Imperative:
    """A simple command, one of :data:`IMPERATIVES` (``Imperative("take_picture")``)."""

    name: str

    def __post_init__(self) -> None:
        if self.name not in IMPERATIVES:
            raise ValueError(f"Imperative: name must be one of {', '.join(IMPERATIVES)}, got {self.name!r}")


@dataclass(frozen=True)
class SetParameter:
    """Set parameter ``name`` to ``value``, in its SI unit (``PARAMETERS[name].unit``)."""

    name: str
    value: float

    def __post_init__(self) -> None:
        param = _check_parameter(self.name, "set")
        value = _check_number("SetParameter: value", self.value)
        lo, hi = param.minimum * param.to_si, param.maximum * param.to_si
        if not lo <= value <= hi:
            raise ValueError(f"SetParameter: {self.name} must be in [{lo:g}, {hi:g}] {param.unit}, "
                             f"got {value:g}")
        object.__setattr__(self, "value", value)


@dataclass(frozen=True)
class ScaleParameter:
    """Multiply parameter ``name`` by ``factor`` (double = 2, "increase by 10 percent" = 1.1).

    The executor clips the result to the parameter's range (:meth:`Parameter.clip`).
    """

    name: str
    factor: float

    def __post_init__(self) -> None:
        _check_parameter(self.name, "scale")
        factor = _check_number("ScaleParameter: factor", self.factor)
        if not SCALE_RANGE[0] <= factor <= SCALE_RANGE[1]:
            raise ValueError(f"ScaleParameter: factor must be in [{SCALE_RANGE[0]:g}, {SCALE_RANGE[1]:g}], "
                             f"got {factor:g}")
        object.__setattr__(self, "factor", factor)


@dataclass(frozen=True)
class GoToDepth:
    """Go to and hold ``metres`` below the surface."""

    metres: float

    def __post_init__(self) -> None:
        PARAMETERS["depth"].check(_check_number("GoToDepth: metres", self.metres))
        object.__setattr__(self, "metres", float(self.metres))


@dataclass(frozen=True)
class ExecuteMacro:
    """Run the commands recorded as macro ``id`` (expanded by the interpreter)."""

    id: int

    def __post_init__(self) -> None:
        _check_macro(self.id)


@dataclass(frozen=True)
class Repeat:
    """Run ``commands`` ``times`` times in a row."""

    times: int
    commands: tuple

    def __post_init__(self) -> None:
        lo, hi = REPEAT_RANGE
        if isinstance(self.times, bool) or not isinstance(self.times, int) or not lo <= self.times <= hi:
            raise ValueError(f"Repeat: times must be an int in [{lo}, {hi}], got {self.times!r}")
        object.__setattr__(self, "commands", _check_commands(self.commands, _STEP, "Repeat"))


_STEP = (Imperative, SetParameter, ScaleParameter, GoToDepth, ExecuteMacro, Repeat)


@dataclass(frozen=True)
class RecordMacro:
    """Record ``commands`` as macro ``id``, replacing what it held; runs nothing by itself."""

    id: int
    commands: tuple

    def __post_init__(self) -> None:
        _check_macro(self.id)
        object.__setattr__(self, "commands", _check_commands(self.commands, _STEP, "RecordMacro"))


#: Any typed command.
Command = Imperative | SetParameter | ScaleParameter | GoToDepth | RecordMacro | ExecuteMacro | Repeat


#: Most commands a program or a recorded macro may run once its repeats are unrolled. A diver's
#: command takes seconds, so a thousand is past an hour's dive; and without a bound a macro that
#: repeats another nine times, nested, unrolls to 99**9 commands from a few short sentences.
MAX_PROGRAM_COMMANDS = 1000


def program_length(commands) -> int:
    """How many commands ``commands`` run with every :class:`Repeat` unrolled (a macro executed
    inside counts as one step: expand macros first), computed without unrolling them."""
    n = 0
    for c in commands:
        n += c.times * program_length(c.commands) if isinstance(c, Repeat) else 1
    return n
