"""The degradation bench: clean renders through clipping or coarse JPEG, read and scored."""
import pytest

from hri_sim.bench.degrade import (
    CLIPPED_JPEG,
    CLIPS,
    DIM_QUALITIES,
    QUALITIES,
    format_degrade_table,
    main,
    measure_degrade,
)


def test_rows_score_every_fault_and_clipped_cards_read_right():
    rows = measure_degrade(footprints=(48,), step=32)
    assert [r.fault for r in rows] == ([f"clipped x{g:g} {o:+g}" for g, o in CLIPS] + [f"JPEG quality {q}" for q in QUALITIES]
                                       + [f"JPEG quality {q}, in a textured frame" for q in QUALITIES[:3]]
                                       + [f"blurred, noisy, clipped x{g:g} {o:+g}, then JPEG quality {q}"
                                          for g, o, q in CLIPPED_JPEG]
                                       + [f"JPEG quality {q}, the file's steps" for q in QUALITIES[:3]]
                                       + [f"JPEG quality {q}, dim card in a textured frame" for q in DIM_QUALITIES]
                                       + [f"JPEG quality {q}, dim card in a small flat frame" for q in DIM_QUALITIES])
    for r in rows:
        assert r.cards == 8 and 0 <= r.bits <= 8 and r.wrong_values <= r.wrong_bits
    # The clipped pixels are left out of the fit: nothing wrong, nearly every bit read.
    for r in rows[:len(CLIPS)]:
        assert r.wrong_bits == 0 and r.bits >= 7.0, r
    # Given the file's own steps, no coarse JPEG leaves a wrong bit; nor does a dim card's JPEG.
    for r in rows[-3 - 2 * len(DIM_QUALITIES):]:
        assert r.wrong_bits == 0, r
    table = format_degrade_table(rows)
    assert table.splitlines()[0] == "| fault | 48 px: bits (wrong bits / values) |"
    last = rows[len(CLIPS) + len(QUALITIES) - 1]
    assert f"| JPEG quality 90 | {last.bits:.2f} ({last.wrong_bits} / {last.wrong_values}) |" in table


def test_bad_arguments_exit_2_naming_them(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--step", "0"])
    assert e.value.code == 2 and "step must be an int >= 1, got 0" in capsys.readouterr().err
    with pytest.raises(ValueError, match="footprint must be an int >= 16, got 8"):
        measure_degrade(footprints=(8,))
    with pytest.raises(ValueError, match=r"footprint must be an int in \[16, 200\] px, got 3000"):
        measure_degrade(footprints=(3000,))
