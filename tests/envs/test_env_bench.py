"""``hri-sim bench env``: a short real run gives one row per case, pinned to one CPU."""
import os

import pytest

from hri_sim.bench.env import ENV_BENCH_CASES, run_env_bench


def test_env_bench_short_run_reports_every_case_and_restores_affinity():
    before = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    table = run_env_bench(steps=3, seed=1)
    rows = [line for line in table.splitlines() if line.startswith("| ") and "steps/s" not in line]
    assert len(rows) == len(ENV_BENCH_CASES)
    for (label, *_), row in zip(ENV_BENCH_CASES, rows):
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[0] == label and float(cells[1]) > 0
    assert "OpenGL backend: none" not in table
    if before is not None:
        assert "pinned to CPU" in table
        assert os.sched_getaffinity(0) == before


def test_env_bench_rejects_a_bad_step_count():
    with pytest.raises(ValueError, match="steps must be an int >= 1"):
        run_env_bench(steps=0)
