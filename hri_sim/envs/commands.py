"""``hri-sim train ENV_ID`` and ``hri-sim eval POLICY --env ENV_ID``: learn and compare policies.

``train`` runs the cross-entropy method (:mod:`hri_sim.envs.train`) with a progress bar and writes
the weights (JSON), a model card (Markdown) and the learning curve (PNG) side by side, by default
in ``policies/``. ``eval`` prints mean ± std return and success rate of a policy beside the
scripted controller and a random policy, all on the same fixed seeds and on the env the policy
file records (its ``env_kwargs``).
"""
from __future__ import annotations

from hri_sim.cli import add_command, int_at_least

__all__ = ["register"]


def register(sub) -> None:
    p = add_command(
        sub, "train", help="train a linear policy with the cross-entropy method",
        description="Train a linear policy over an environment's feature observations with the "
                    "cross-entropy method, starting by default from a least-squares fit to the "
                    "scripted controller. Writes the weights (JSON), a model card (Markdown: env id, "
                    "seeds, budget, held-out score) and the learning curve (PNG) side by side, by "
                    "default in policies/ as <env>_cem.json; an existing file is replaced only with "
                    "--overwrite, checked before training starts.",
        examples=("hri-sim train hri_sim/TagApproach-v0 -o out/tag_approach_cem.json",
                  "hri-sim train hri_sim/DiverCommand-v0 --iterations 20 --population 16 --seed 1 -o out/dc.json",
                  """hri-sim train hri_sim/TagApproach-v0 --env-kwargs '{"distance_range": [6, 6]}' -o out/far.json""",
                  "hri-sim train hri_sim/TagApproach-v0 --overwrite   # retrain the shipped policy"))
    p.add_argument("env_id", metavar="ENV_ID", help="e.g. hri_sim/TagApproach-v0")
    p.add_argument("--env-kwargs", default=None, metavar="JSON",
                   help="arguments for gymnasium.make as a JSON object, e.g. '{\"camera_size\": [96, 96]}' "
                        "(recorded in the policy file, which eval then runs on; obs_mode is always features)")
    p.add_argument("--iterations", type=int_at_least(1), default=10, metavar="N",
                   help="CEM generations (default 10)")
    p.add_argument("--population", type=int_at_least(1), default=12, metavar="N",
                   help="candidates per generation (default 12)")
    p.add_argument("--elite", type=int_at_least(1), default=3, metavar="N",
                   help="candidates kept per generation (default 3)")
    p.add_argument("--episodes", type=int_at_least(1), default=1, metavar="N",
                   help="episodes per candidate (default 1)")
    p.add_argument("--init", choices=("imitation", "zeros"), default="imitation",
                   help="start from a least-squares fit to the scripted policy (default) or from zeros")
    p.add_argument("--imitation-episodes", type=int_at_least(1), default=4, metavar="N",
                   help="scripted episodes recorded for --init imitation (default 4)")
    p.add_argument("--init-std", type=float, default=0.3, metavar="STD",
                   help="initial standard deviation of every parameter (default 0.3)")
    p.add_argument("--select-episodes", type=int_at_least(0), default=3, metavar="N",
                   help="episodes on which the final mean and the run's best candidate are compared at the "
                        "end; the better is saved (default 3; 0: the final mean)")
    p.add_argument("--seed", type=int_at_least(0), default=0, metavar="N", help="training seed (default 0)")
    p.add_argument("--eval-episodes", type=int_at_least(0), default=10, metavar="N",
                   help="held-out episodes scored for the model card (default 10; 0 skips)")
    p.add_argument("--eval-seed", type=int_at_least(0), default=1000, metavar="N",
                   help="first held-out seed (default 1000)")
    p.add_argument("-o", "--out", default=None, metavar="FILE.json",
                   help="policy file (.json); default policies/<env>_cem.json")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing policy file (and its model card and curve)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_train)

    p = add_command(
        sub, "eval", help="score a policy beside the scripted and a random one",
        description="Run a policy for N episodes on fixed seeds and print its mean ± std return and "
                    "success rate beside those of the scripted controller and of a random policy on "
                    "the same seeds. A learned policy's file records the arguments its env was made "
                    "with (env_kwargs): every policy runs on an env made with them, and the output "
                    "says which.",
        examples=("hri-sim eval policies/tag_approach_cem.json --env hri_sim/TagApproach-v0",
                  "hri-sim eval scripted --env hri_sim/DiverCommand-v0 --episodes 5 --seed 0"))
    p.add_argument("policy", metavar="POLICY", help="policy file (.json/.toml, in policies/ or a path), "
                   "'scripted' or 'random'")
    p.add_argument("--env", required=True, dest="env_id", metavar="ENV_ID", help="environment id")
    p.add_argument("--episodes", type=int_at_least(1), default=10, metavar="N",
                   help="episodes per policy (default 10)")
    p.add_argument("--seed", type=int_at_least(0), default=1000, metavar="N",
                   help="first episode seed (default 1000)")
    p.set_defaults(func=_eval)


def _check_env_id(env_id: str) -> None:
    from hri_sim.envs import ENV_IDS  # noqa: PLC0415

    if env_id not in ENV_IDS:
        raise ValueError(f"unknown environment {env_id!r}; hri_sim environments: {', '.join(ENV_IDS)}")


def _train(args) -> int:
    import os  # noqa: PLC0415
    from pathlib import Path  # noqa: PLC0415

    import hri_sim  # noqa: F401, PLC0415  (registers the ids)
    from hri_sim._checks import is_finite_real, output_folder  # noqa: PLC0415
    from hri_sim.envs.policies import policies_dir, policy_slug  # noqa: PLC0415
    from hri_sim.envs.train import (  # noqa: PLC0415
        CemConfig,
        baselines,
        check_env_kwargs,
        compare,
        save_artifacts,
        train_cem,
    )

    _check_env_id(args.env_id)
    env_kwargs = _env_kwargs_option(args.env_kwargs)
    check_env_kwargs(args.env_id, env_kwargs)
    if not is_finite_real(args.init_std) or args.init_std <= 0:  # named as the option, not the config field
        raise ValueError(f"--init-std must be a finite number > 0, got {args.init_std!r}")
    if args.elite > args.population:  # named as the options are, before the config's own check
        raise ValueError(f"--elite ({args.elite}) must be at most --population ({args.population}); "
                         "give a smaller --elite")
    config = CemConfig(iterations=args.iterations, population=args.population, elite=args.elite,
                       episodes=args.episodes, init=args.init, imitation_episodes=args.imitation_episodes,
                       init_std=args.init_std, seed=args.seed, select_episodes=args.select_episodes)
    if args.out is not None and not args.out.strip():
        raise ValueError("--out must name a .json file, got an empty name")
    out = Path(args.out) if args.out is not None else policies_dir() / f"{policy_slug(args.env_id)}_cem.json"
    if out.suffix != ".json":
        raise ValueError(f"--out must be a .json file, got {out}")
    # Before any training: a run must not silently replace a policy (the shipped ones included).
    taken = [p for p in (out, out.with_suffix(".md"), out.with_name(out.stem + "_curve.png")) if p.exists()]
    if taken and not args.overwrite:
        raise ValueError(f"{taken[0]} exists; give another -o FILE.json, or --overwrite to replace it")
    output_folder(out.parent, option="--out")
    for p in (out, out.with_suffix(".md"), out.with_name(out.stem + "_curve.png")):
        if p.is_dir():
            raise ValueError(f"--out: {p} is a directory; give -o FILE.json whose files (.json, .md, "
                             "_curve.png) can be written")
        if p.exists() and not os.access(p, os.W_OK):
            raise ValueError(f"--out: {p} exists and is not writable")
    result = train_cem(args.env_id, config, env_kwargs=env_kwargs, progress=not args.quiet)
    scores = None
    if args.eval_episodes:
        scores = compare(args.env_id, {"learned": result.policy, **baselines(args.env_id, args.eval_seed)},
                         episodes=args.eval_episodes, seed=args.eval_seed, env_kwargs=result.env_kwargs,
                         progress=not args.quiet)
    paths = save_artifacts(result, out, scores=scores, eval_seed=args.eval_seed)
    if scores:
        print(_table(args.env_id, scores, args.eval_seed, env_kwargs=result.env_kwargs, source="--env-kwargs"))
    for kind, path in paths.items():
        print(f"{kind}: {path}")
    return 0


def _env_kwargs_option(text: str | None) -> dict:
    """``--env-kwargs``: a JSON object (an empty dict when the option is not given)."""
    import json

    if text is None:
        return {}
    try:
        value, why = json.loads(text), ""
    except json.JSONDecodeError as exc:
        value, why = None, f" ({exc})"
    if isinstance(value, dict):
        return value
    raise ValueError(f"--env-kwargs must be a JSON object of env arguments, e.g. '{{\"camera_size\": [96, 96]}}'"
                     f"{why}, got {text!r}")


def _recorded_env_kwargs(policy, spec: str) -> dict:
    """The arguments a policy file records for its env (``env_kwargs``; none for the built-in
    policies and the scripted files)."""
    env_kwargs = getattr(policy, "meta", {}).get("env_kwargs", {})
    if isinstance(env_kwargs, dict):
        return env_kwargs
    raise ValueError(f"{spec}: env_kwargs must be an object of the env's arguments, got {type(env_kwargs).__name__}")


def _table(env_id: str, scores: dict, seed: int, *, env_kwargs: dict | None = None, source: str = "") -> str:
    """The scores as a Markdown table, after a line naming the env's arguments beyond obs_mode
    (``env_kwargs``) and where they come from (``source``), when there are any."""
    from hri_sim.envs.train import env_kwargs_text

    n = next(iter(scores.values()))["episodes"]
    rows = [f"{env_id}: {n} episode{'' if n == 1 else 's'} per policy, seeds {seed}..{seed + n - 1}"]
    extra = {k: v for k, v in (env_kwargs or {}).items() if k != "obs_mode"}
    if extra:
        rows.append(f"every policy on {env_id} made with {env_kwargs_text(extra)} ({source})")
    rows += ["", "| policy | return (mean ± std) | success rate | mean length |", "|---|---|---|---|"]
    for name, s in scores.items():
        rows.append(f"| {name} | {s['mean_return']:.2f} ± {s['std_return']:.2f} | {s['success_rate']:.2f} | "
                    f"{s['mean_length']:.0f} |")
    return "\n".join(rows)


def _eval(args) -> int:
    from pathlib import Path  # noqa: PLC0415

    import hri_sim  # noqa: F401, PLC0415
    from hri_sim.envs.policies import LinearPolicy, load_policy  # noqa: PLC0415
    from hri_sim.envs.train import baselines, check_env_kwargs, compare  # noqa: PLC0415

    _check_env_id(args.env_id)
    # "scripted" means the env's scripted policy file when there is one, as in the baselines.
    policy = baselines(args.env_id, args.seed)["scripted"] if args.policy == "scripted" \
        else load_policy(args.policy, seed=args.seed)
    env_of = getattr(policy, "meta", {}).get("env")
    if env_of is not None and env_of != args.env_id:
        raise ValueError(f"{args.policy} was {'trained' if isinstance(policy, LinearPolicy) else 'written'} "
                         f"for {env_of}, not {args.env_id}")
    name = args.policy if args.policy in ("scripted", "random") else Path(args.policy).stem
    if name != args.policy and name in ("scripted", "random"):  # a file named like a baseline keeps its suffix
        name = Path(args.policy).name
    # The env the policy was trained on: every row runs on it, so that they compare alike.
    env_kwargs = _recorded_env_kwargs(policy, args.policy)
    try:
        check_env_kwargs(args.env_id, env_kwargs)
    except ValueError as exc:
        raise ValueError(f"{args.policy}: {exc}") from None
    others = {k: v for k, v in baselines(args.env_id, args.seed).items() if k != name}
    scores = compare(args.env_id, {name: policy, **others}, episodes=args.episodes, seed=args.seed,
                     env_kwargs=env_kwargs)
    print(_table(args.env_id, scores, args.seed, env_kwargs=env_kwargs,
                 source=f"the env_kwargs recorded in {args.policy}"))
    return 0
