"""``hri-sim bench (tags | sim | env)``: print a benchmark table (Markdown) to stdout."""
from __future__ import annotations

import importlib

from hri_sim.cli import add_command, int_at_least

__all__ = ["register"]

# bench name -> (module, function returning the table)
BENCHES = {
    "tags": ("hri_sim.bench.tags", "run_tags_bench"),
    "sim": ("hri_sim.bench.sim", "run_sim_bench"),
    "env": ("hri_sim.bench.env", "run_env_bench"),
}


def register(sub) -> None:
    p = add_command(
        sub, "bench", help="benchmarks: tags, sim, env",
        description="Print a benchmark's tables (Markdown) to stdout. tags: bits vouched by the Fourier "
                    "tag, AprilTag 36h11 and ArUco 4x4 decode rates, time per 640x480 frame and false "
                    "detections, all on the same frames of one camera chain. sim: render, water model "
                    "and physics times and the episode's real-time factor. env: the environments' steps "
                    "per second, split into physics, rendering, detection and the rest. The README "
                    "explains each table.",
        examples=("hri-sim bench tags", "hri-sim bench env --quick", "hri-sim bench sim --seed 1"))
    p.add_argument("which", choices=sorted(BENCHES), help="which benchmark")
    p.add_argument("--seed", type=int_at_least(0), default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("--quick", action="store_true", help="a fast, smaller run")
    p.set_defaults(func=_bench)


#: Packages of the ``bench`` extra (import name: distribution) the benches compare against.
BENCH_EXTRA = {"pupil_apriltags": "pupil-apriltags", "skimage": "scikit-image"}


def _bench(args) -> int:
    from hri_sim.cli import CliError

    module, fn = BENCHES[args.which]
    try:
        run = getattr(importlib.import_module(module), fn)
        if args.which == "tags":
            table = run(seed=args.seed, quick=args.quick)
        else:
            table = run(args)
    except ModuleNotFoundError as exc:
        if exc.name not in BENCH_EXTRA:
            raise
        raise CliError(f"the {args.which} bench needs {BENCH_EXTRA[exc.name]} (the bench extra): "
                       "pip install -e '.[bench]', or make bench, which installs it") from None
    print(table)
    return 0
