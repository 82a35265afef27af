"""Water presets: per-channel attenuation and veiling light of the Jerlov water types, as data.

The numbers live in ``presets.toml`` beside this module (their source and derivation are stated
there and in :mod:`hri_sim.water.jerlov`); this module loads and validates them, so a malformed
file fails with the file, the preset and the field named, and an unknown preset name lists the
valid ones.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from hri_sim._checks import is_finite_real, read_text_file

__all__ = ["WaterPreset", "WATER_TYPES", "load_presets", "water_preset", "PRESETS_PATH"]

#: The file the presets are read from.
PRESETS_PATH = Path(__file__).with_name("presets.toml")

#: Names of the presets shipped with hri_sim (Jerlov oceanic I, III; coastal 1, 5, 9).
WATER_TYPES = ("I", "III", "1C", "5C", "9C")

_FIELDS = ("description", "beta_D", "beta_B", "B_inf")


@dataclass(frozen=True)
class WaterPreset:
    """Optical properties of one water type for the image formation model.

    Attributes
    ----------
    name : str
        Preset name, e.g. ``"5C"``.
    description : str
        One line for people.
    beta_d : (3,) tuple of float
        Wideband attenuation of the direct signal, R, G, B, 1/m.
    beta_b : (3,) tuple of float
        Wideband backscatter coefficient, R, G, B, 1/m.
    b_inf : (3,) tuple of float
        Veiling light (backscatter at infinite range), linear R, G, B in [0, 1].

    Raises
    ------
    ValueError
        Naming the field, if ``name`` or ``description`` is not a string, or a coefficient is
        not 3 finite numbers in its range: the rules a presets file is read by. The triples may
        be given as lists, tuples or 1-D arrays and are kept as tuples of float.
    """

    name: str
    description: str
    beta_d: tuple[float, float, float]
    beta_b: tuple[float, float, float]
    b_inf: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ValueError(f"WaterPreset name must be a string, got {self.name!r}")
        checked = _checked_fields(self.description, self.beta_d, self.beta_b, self.b_inf,
                                  where=f"WaterPreset {self.name!r}",
                                  keys=("description", "beta_d", "beta_b", "b_inf"))
        for key, value in checked.items():
            object.__setattr__(self, key, value)


def _checked_fields(description, beta_d, beta_b, b_inf, *, where: str, keys: tuple[str, str, str, str]) -> dict:
    """The fields of a :class:`WaterPreset` after the one set of rules both the class and a
    presets file are held to, by attribute name; ``keys`` are the names the messages give the
    fields (the file spells them ``beta_D``, ``beta_B``, ``B_inf``)."""
    if not isinstance(description, str):
        raise ValueError(f"{where} {keys[0]} must be a string, got {description!r}")
    return {"description": description,
            "beta_d": _triple(beta_d, f"{where} {keys[1]}", positive=True),
            "beta_b": _triple(beta_b, f"{where} {keys[2]}", positive=True),
            "b_inf": _triple(b_inf, f"{where} {keys[3]}", upper=1.0)}


def _triple(value, where: str, *, upper: float | None = None, positive: bool = False
            ) -> tuple[float, float, float]:
    sequence = isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1)
    ok = sequence and len(value) == 3 and all(
        is_finite_real(x) and (x > 0 if positive else x >= 0) and (upper is None or x <= upper) for x in value)
    if not ok:
        bound = f"[0, {upper:g}]" if upper is not None else ("> 0" if positive else ">= 0")
        raise ValueError(f"{where} must be a list of 3 finite numbers {bound} (R, G, B), got {value!r}")
    return tuple(float(x) for x in value)  # type: ignore[return-value]


def _parse(doc: dict, source: str) -> dict[str, WaterPreset]:
    presets = {}
    for name, table in doc.items():
        where = f"{source}: [{name}]"
        if not isinstance(table, dict):
            raise ValueError(f"{where} must be a table with fields {', '.join(_FIELDS)}, got {table!r}")
        unknown = sorted(set(table) - set(_FIELDS))
        missing = [f for f in _FIELDS if f not in table]
        if unknown or missing:
            raise ValueError(f"{where}: fields must be exactly {', '.join(_FIELDS)}; "
                             f"unknown {unknown}, missing {missing}")
        # The class's own rules, with the file's names for the fields in the message.
        presets[name] = WaterPreset(name=name, **_checked_fields(
            table["description"], table["beta_D"], table["beta_B"], table["B_inf"], where=where,
            keys=("description", "beta_D", "beta_B", "B_inf")))
    if not presets:
        raise ValueError(f"{source}: no water presets defined")
    return presets


def load_presets(path: str | Path | None = None) -> dict[str, WaterPreset]:
    """Read and validate a presets file (default: the shipped ``presets.toml``).

    Raises
    ------
    ValueError
        Naming the file, the preset and the field when the file is malformed.
    """
    if path is None:
        return dict(_shipped())
    return _read(Path(path))


def _read(path: Path) -> dict[str, WaterPreset]:
    try:
        doc = tomllib.loads(read_text_file(path, what="water presets .toml"))
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    return _parse(doc, str(path))


@lru_cache(maxsize=1)
def _shipped() -> dict[str, WaterPreset]:
    return _read(PRESETS_PATH)


def water_preset(name: str | WaterPreset) -> WaterPreset:
    """The shipped preset called ``name`` (a :class:`WaterPreset` passes through).

    Raises
    ------
    ValueError
        If there is no such preset; the message lists the valid names.
    """
    if isinstance(name, WaterPreset):
        return name
    presets = _shipped()
    if not isinstance(name, str) or name not in presets:
        raise ValueError(f"unknown water preset {name!r}; valid presets: {', '.join(presets)}")
    return presets[name]
