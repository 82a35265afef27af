"""The ideal readers that bound what the tags bench's pixels hold."""
import pytest

from hri_sim.bench.bound import format_bound_table, reading_bound


def test_ideal_readers_read_more_on_larger_discs_and_never_lie():
    rows = reading_bound(seed=0, trials=3, footprints=(12, 32))
    small, large = rows
    for r in rows:
        assert r.wrong_known == 0 and r.wrong_nuisance == 0
        assert 0 <= r.nuisance <= 8 and 0 <= r.known <= 8
        assert 2.0 < r.noise < 4.0  # sensor sigma 3, less what JPEG smooths
    assert large.nuisance >= small.nuisance + 3
    assert "geometry linearised" in format_bound_table(rows)


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="trials"):
        reading_bound(trials=0)
    with pytest.raises(ValueError, match="footprint"):
        reading_bound(footprints=(-3,))
