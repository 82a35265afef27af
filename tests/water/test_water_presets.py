"""Water presets: the shipped numbers are the stated derivation, and bad files fail clearly."""
from __future__ import annotations

import numpy as np
import pytest

from hri_sim.water import PRESETS_PATH, WATER_TYPES, load_presets, water_preset
from hri_sim.water.jerlov import JERLOV_KD, derive_preset


def test_shipped_presets_are_the_jerlov_derivation():
    presets = load_presets()
    assert tuple(presets) == WATER_TYPES
    for name, p in presets.items():
        want = derive_preset(name)
        for field, got in (("beta_D", p.beta_d), ("beta_B", p.beta_b), ("B_inf", p.b_inf)):
            np.testing.assert_allclose(got, want[field], atol=6e-5, err_msg=f"{name} {field}")


def test_presets_order_the_water_types_physically():
    clear, turbid = water_preset("I"), water_preset("9C")
    # Clear ocean: red dies first, blue travels furthest.
    assert clear.beta_d[0] > clear.beta_d[1] > clear.beta_d[2]
    # Yellow substance in turbid coastal water absorbs blue most.
    assert turbid.beta_d[2] > turbid.beta_d[0]
    # Turbidity grows along the coastal series in every channel.
    for a, b in (("1C", "5C"), ("5C", "9C")):
        assert all(x < y for x, y in zip(water_preset(a).beta_d, water_preset(b).beta_d))
    # The veiling light of clear ocean water is blue.
    assert np.argmax(clear.b_inf) == 2


def test_unknown_preset_lists_the_valid_ones():
    with pytest.raises(ValueError) as e:
        water_preset("murky")
    msg = str(e.value)
    assert "'murky'" in msg
    for name in WATER_TYPES:
        assert name in msg


def test_unknown_jerlov_type_in_derivation():
    with pytest.raises(ValueError, match="one of"):
        derive_preset("II")
    assert set(WATER_TYPES) <= set(JERLOV_KD)


@pytest.mark.parametrize("body, fragment", [
    ('[X]\ndescription = "x"\nbeta_D = [0.1, 0.1]\nbeta_B = [0.1, 0.1, 0.1]\nB_inf = [0.1, 0.1, 0.1]\n',
     "[X] beta_D must be a list of 3"),
    ('[X]\ndescription = "x"\nbeta_D = [0.1, 0.1, 0.1]\nbeta_B = [0.1, 0.1, 0.1]\nB_inf = [0.1, 0.1, 2.0]\n',
     "[X] B_inf must be a list of 3 finite numbers [0, 1]"),
    ('[X]\ndescription = "x"\nbeta_D = [0.1, 0.1, 0.0]\nbeta_B = [0.1, 0.1, 0.1]\nB_inf = [0.1, 0.1, 0.1]\n',
     "[X] beta_D must be a list of 3 finite numbers > 0"),
    ('[X]\ndescription = "x"\nbeta_D = [0.1, 0.1, 0.1]\nbeta_B = [0.1, 0.1, 0.1]\nB_inf = [0.1, 0.1, 0.1]\ncolour = 1\n',
     "unknown ['colour']"),
    ('[X]\nbeta_D = [0.1, 0.1, 0.1]\n', "missing ['description', 'beta_B', 'B_inf']"),
    ("[X\n", "not valid TOML"),
])
def test_malformed_presets_file_names_file_preset_and_field(tmp_path, body, fragment):
    path = tmp_path / "water.toml"
    path.write_text(body)
    with pytest.raises(ValueError) as e:
        load_presets(path)
    assert str(path) in str(e.value)
    assert fragment in str(e.value)


def test_presets_file_is_documented_with_its_source():
    text = PRESETS_PATH.read_text()
    for needle in ("Jerlov", "Table XXVII", "Akkaynak", "Solonenko", "derivation"):
        assert needle in text


GOOD = {"description": "", "beta_d": (0.1, 0.1, 0.1), "beta_b": (0.1, 0.1, 0.1), "b_inf": (0.2, 0.2, 0.2)}


@pytest.mark.parametrize("field, value, fragment", [
    ("beta_d", (-1.0, float("nan"), 0.1), "WaterPreset 'x' beta_d must be a list of 3 finite numbers > 0"),
    ("beta_d", (0.1, 0.1), "WaterPreset 'x' beta_d must be a list of 3"),
    ("beta_b", (0.1, 0.0, 0.1), "WaterPreset 'x' beta_b must be a list of 3 finite numbers > 0"),
    ("b_inf", (2.0, 2.0, 2.0), "WaterPreset 'x' b_inf must be a list of 3 finite numbers [0, 1]"),
    ("b_inf", (True, 0.1, 0.1), "WaterPreset 'x' b_inf must be"),
    ("b_inf", "abc", "WaterPreset 'x' b_inf must be"),
    ("description", None, "WaterPreset 'x' description must be a string"),
])
def test_a_hand_made_preset_is_held_to_the_files_rules(field, value, fragment):
    from hri_sim.water import WaterPreset
    from hri_sim.world import WorldConfig

    with pytest.raises(ValueError) as e:
        WaterPreset("x", **{**GOOD, field: value})
    assert fragment in str(e.value)
    with pytest.raises(ValueError, match="WaterPreset 'x'"):
        WorldConfig(water=WaterPreset("x", **{**GOOD, field: value}))


def test_a_hand_made_preset_keeps_its_numbers_as_tuples_of_float():
    from hri_sim.water import WaterImageModel, WaterPreset

    p = WaterPreset("x", "mine", [0.1, 0.2, 0.3], np.array([0.1, 0.1, 0.1]), (0, 0.5, 1))
    assert p.beta_d == (0.1, 0.2, 0.3) and p.beta_b == (0.1, 0.1, 0.1) and p.b_inf == (0.0, 0.5, 1.0)
    assert all(type(x) is float for x in p.beta_b + p.b_inf)
    with pytest.raises(ValueError, match="WaterPreset name must be a string"):
        WaterPreset(3, **GOOD)
    out = WaterImageModel(p, noise_sigma=0, shot_noise=0).apply(np.full((2, 2, 3), 100, np.uint8), np.full((2, 2), 5.0))
    assert out.shape == (2, 2, 3) and out.max() < 255
