"""DiverCommand-v0: checker, determinism, reward terms, a sentence read and carried out, errors."""
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hri_sim  # noqa: F401
from hri_sim.envs import DiverCommandEnv
from hri_sim.envs.policies import RandomPolicy, ScriptedPolicy

ID = "hri_sim/DiverCommand-v0"


@pytest.mark.parametrize("obs_mode", ["features", "image", "both"])
def test_check_env_passes_with_warnings_as_errors(obs_mode):
    env = gym.make(ID, obs_mode=obs_mode, render_mode="rgb_array", camera_size=(96, 72))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_same_seed_same_rollout_and_terms_sum_to_the_reward():
    def run(seed):
        env = gym.make(ID, camera_size=(96, 72))
        obs, _ = env.reset(seed=seed)
        pol = RandomPolicy(seed=5)
        pol.reset(env)
        out, rewards = [obs], []
        for _ in range(12):
            obs, r, term, trunc, info = env.step(pol.act(obs))
            terms = {k: v for k, v in info.items() if k.startswith("reward_")}
            assert set(terms) == {"reward_command", "reward_tracking", "reward_control", "reward_collision"}
            assert r == pytest.approx(sum(terms.values()), abs=1e-12)
            out.append(obs)
            rewards.append(r)
        env.close()
        return np.array(out), rewards

    a, b, c = run(2), run(2), run(3)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]
    assert not np.array_equal(a[0][0], c[0][0])  # the start pose is drawn from the seed


def test_scripted_policy_reads_the_sentence_and_carries_it_out():
    # The default scenario: "start take_picture and turn_left go" at 1.5 m, read at 320x240.
    env = gym.make(ID)
    pol = ScriptedPolicy()
    obs, _ = env.reset(seed=0)
    pol.reset(env)
    total, info = 0.0, {}
    for _ in range(240):
        obs, r, term, trunc, info = env.step(pol.act(obs))
        total += r
        if term or trunc:
            break
    env.close()
    assert info["tokens"] == ["start", "take_picture", "and", "turn_left", "go"]
    assert info["commands"] == ["take_picture:ok", "turn_left:ok"]
    assert term and info["is_success"] and info["pictures"] == 1
    assert total > 9.0  # two commands at +5 each, small tracking and control costs


def test_a_forward_that_stops_short_of_the_diver_is_judged_right():
    # forward_card_away: "start forward repeat 3 go", the card put away after "go". The controller
    # stops the second and third forward short of where the card was last seen (its
    # safety_distance), which is what the scenario expects of it, not a command left undone.
    env = gym.make(ID, scenario="forward_card_away", start_noise=0.0)
    pol = ScriptedPolicy()
    obs, _ = env.reset(seed=0)
    pol.reset(env)
    closest, info = np.inf, {}
    for _ in range(400):
        obs, _, term, trunc, info = env.step(pol.act(obs))
        closest = min(closest, info["distance_to_diver"])
        if term or trunc:
            break
    env.close()
    assert info["commands"] == ["forward:ok"] * 3
    assert term and info["is_success"] and info["outcome"] == "success"
    assert closest > 0.7  # it never swam into the diver to earn them


def test_scenario_errors_name_the_file_or_the_parameter(tmp_path):
    with pytest.raises(FileNotFoundError, match="imperative_close"):
        DiverCommandEnv(scenario="no_such_scenario")
    f = tmp_path / "bare.toml"
    f.write_text('[scenario]\nduration = 5.0\n')
    with pytest.raises(ValueError, match="expect"):
        DiverCommandEnv(scenario=f)
    with pytest.raises(ValueError, match="start_noise"):
        DiverCommandEnv(start_noise=-1.0)
    # A start noise that could move the robot within the world's start clearance of the diver is
    # refused at once, not at some later reset (imperative_close: 2 m apart, so at most 0.707 m).
    with pytest.raises(ValueError, match=r"^start_noise must be at most 0.707 m with .*imperative_close.toml, whose "
                                         r"robot starts 2 m from the diver .* got 0.8$"):
        DiverCommandEnv(start_noise=0.8)
    assert DiverCommandEnv(start_noise=0.7).start_noise == 0.7
    for junk in (None, 123):
        with pytest.raises(ValueError, match=r"scenario must be a scenario file's path or a shipped scenario's "
                                             r"name \(str or Path\), got " + repr(junk)):
            DiverCommandEnv(scenario=junk)


def test_a_scenario_camera_the_world_takes_the_env_takes_too(tmp_path):
    """The env's camera_size range is the world's: a scenario's 1280 px camera is not refused by
    an argument the user never gave."""
    from hri_sim.envs.diver_command import scenarios_dir

    text = (scenarios_dir() / "imperative_close.toml").read_text()
    wide = tmp_path / "wide.toml"
    wide.write_text(text.replace("camera_width = 320", "camera_width = 1280", 1))
    env = gym.make(ID, scenario=str(wide))
    assert env.observation_space is not None and env.unwrapped.camera_size[0] == 1280
    env.close()


def test_reset_reports_the_keys_a_step_reports():
    env = DiverCommandEnv(camera_size=(96, 96))
    _, start = env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(4, np.float32))
    assert set(start) == set(info)
    assert start["is_success"] is False and start["outcome"] is None and start["commands"] == []
    assert all(start[k] == 0.0 for k in start if k.startswith("reward_"))
    env.close()


def test_clearances_the_start_is_within_are_refused_with_the_bound():
    # imperative_close: the robot starts 2 m from the diver's torso and 1.754 m from the card,
    # and start_noise 0.2 may bring it 0.283 m nearer.
    with pytest.raises(ValueError, match=r"^card_clearance must be a finite number >= 0 and below 1.47 m with "
                                         r".*imperative_close.toml, whose robot starts 1.75 m from the card, nearer "
                                         r"by up to 0.283 m with start_noise=0.2 \(a start within it collides at "
                                         r"the first step\), got 100$"):
        DiverCommandEnv(card_clearance=100)
    with pytest.raises(ValueError, match=r"^diver_clearance must be .* below 1.717 m with .*imperative_close.toml, "
                                         r"whose robot starts 2 m from the diver's torso, .* got 1.8$"):
        DiverCommandEnv(diver_clearance=1.8)
    with pytest.raises(ValueError, match=r"^card_clearance must be a finite number >= 0, got -1$"):
        DiverCommandEnv(card_clearance=-1)
    env = DiverCommandEnv(start_noise=0.0, diver_clearance=1.99, card_clearance=1.75)
    assert (env.diver_clearance, env.card_clearance) == (1.99, 1.75)
    # The card's start as the world poses it (the check itself needs no MuJoCo).
    from hri_sim.world.diver import DiverScript

    script = DiverScript(env.scenario.world)
    for t in (0.0, 3.0, 10.0):
        np.testing.assert_allclose(script.card_place(t), script.pose(t).card_position, atol=1e-12)


def test_a_scenario_path_is_looked_up_in_envs_only_while_it_stays_there(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # A relative path that leads out of envs/ is not looked for there, whatever lies beyond it
    # (in a checkout, envs/../README.md is the repository's README: read as a scenario before).
    assert not (tmp_path / ".." / "README.md").exists()
    with pytest.raises(FileNotFoundError, match=r"^scenario '\.\./README\.md' not found \(a path, or one of: .*"
                                                r"imperative_close, macro"):
        DiverCommandEnv(scenario="../README.md")
    # One that stays inside is the shipped scenario it names.
    assert DiverCommandEnv(scenario="envs/../envs/macro.toml").scenario.name == DiverCommandEnv(
        scenario="macro").scenario.name
    (tmp_path / "folder").mkdir()
    for folder in ("folder", tmp_path / "folder"):
        with pytest.raises(ValueError, match=r"^scenario must be a scenario \.toml file's path or a shipped "
                                             r"scenario's name \(one of: .*imperative_close.*\), got '.*folder', "
                                             r"a directory$"):
            DiverCommandEnv(scenario=folder)


def test_a_path_scenario_is_kept_in_the_spec_as_its_string(tmp_path, monkeypatch):
    from pathlib import Path

    from gymnasium.envs.registration import EnvSpec

    from hri_sim.envs.diver_command import scenarios_dir

    monkeypatch.chdir(scenarios_dir())
    env = gym.make(ID, scenario=Path("macro.toml"))
    assert env.spec.kwargs["scenario"] == "macro.toml" and env.unwrapped.spec.kwargs["scenario"] == "macro.toml"
    again = gym.make(EnvSpec.from_json(env.spec.to_json()))  # used to fail: PosixPath not JSON serializable
    assert again.unwrapped.scenario.path == env.unwrapped.scenario.path
    assert DiverCommandEnv(scenario=Path("macro.toml")).spec is None  # made directly: no spec


def test_an_episode_is_truncated_where_its_scenario_ends():
    """The registration sets no step limit: each scenario's episodes last its own duration (macro's
    44 s were cut at the 24 s of the default scenario's 240 steps)."""
    assert gym.spec(ID).max_episode_steps is None
    default, macro = gym.make(ID, camera_size=(96, 72)), gym.make(ID, scenario="macro", camera_size=(96, 72))
    assert default.spec.max_episode_steps is None and macro.spec.max_episode_steps is None
    assert not any(isinstance(e, gym.wrappers.TimeLimit) for e in (default, macro))
    assert (default.unwrapped.scenario_steps, macro.unwrapped.scenario_steps) == (240, 440)
    # Truncation comes from the env itself after scenario_steps steps (3 here, to be quick).
    env = default.unwrapped
    env.scenario_steps = 3
    env.reset(seed=0)
    flags = [env.step(np.zeros(4, np.float32))[3] for _ in range(3)]
    assert flags == [False, False, True]
    # Past its scenario's end the episode is over, as after termination: a step is refused.
    with pytest.raises(RuntimeError, match=r"^the episode was truncated where it ends; call reset\(\) before step\(\)$"):
        env.step(np.zeros(4, np.float32))
    env.reset(seed=0)  # a reset starts the count again
    assert env.step(np.zeros(4, np.float32))[3] is False
    # A shorter max_episode_steps still cuts episodes shorter.
    assert gym.make(ID, max_episode_steps=5).spec.max_episode_steps == 5
    default.close()
    macro.close()
