"""The learning-agent path end to end, on tiny budgets and with no claim on success: train (the
API and ``python -m servoarena.rl``), save, load, and score the loaded agent through a
server's evaluation session exactly as an outside agent is scored."""

import json
import subprocess
import sys

import numpy as np
import pytest

import servoarena
import servoarena.rl
from servoarena.client import Client
from servoarena.rl.wrappers import HISTORY, SCALE

from conftest import BINARY

ENV = "ThreePoints-FreeCamera-v1"
TINY = {"n_envs": 2, "n_steps": 256, "batch_size": 64}
SCALED = [{SCALE: {"scale": 0.1}}]
KEEPS_TWO = [{SCALE: {"scale": 0.1}}, {HISTORY: {"k": 2}}]


def assert_replays_in_process(agent, run):
    """The same agent on the scored run's public seeds, in-process, ends every episode the same way."""
    env = servoarena.make(agent.env_id)
    for episode in run["episodes"]:
        obs, info = env.reset(seed=episode["seed"])
        steps = 0
        while True:
            obs, _, terminated, truncated, info = env.step(agent(obs, info))
            steps += 1
            if terminated or truncated:
                break
        assert (steps, info["is_success"]) == (episode["steps"], episode["success"])


@pytest.fixture(scope="module")
def token(server_db, server_url):
    out = subprocess.run(
        [BINARY, "token", "create", "--name", "pytest-rl", "--db", server_db], check=True, capture_output=True, text=True
    ).stdout
    return json.loads(out)["token"]


@pytest.fixture(scope="module")
def agent_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("agent")
    return servoarena.rl.train(
        ENV, "ppo", out=out, steps=1024, seed=3, eval_every=512, eval_episodes=2, progress_bar=False, overrides=TINY
    )


def test_training_writes_the_model_its_normalisation_a_card_and_curves(agent_dir):
    for name in ["model.zip", "vecnormalize.pkl", "card.json", "curves.png"]:
        assert (agent_dir / name).stat().st_size > 0, name
    assert (agent_dir / "curves.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    card = json.loads((agent_dir / "card.json").read_text())
    assert (card["env_id"], card["algo"], card["seed"], card["steps"]) == (ENV, "ppo", 3, 1024)
    assert card["hyperparams"]["n_envs"] == 2 and card["hyperparams"]["env_wrapper"] == SCALED
    assert "--env ThreePoints-FreeCamera-v1" in card["command"] and card["wall_s"] > 0
    assert [p["steps"] for p in card["curve"]] == [512, 1024]
    for point in card["curve"]:
        assert 0 <= point["success_rate"] <= 1 and point["median_final_error"] > 0
        assert 1 <= point["mean_length"] <= 500
    assert card["curve_seeds"][0] == servoarena.rl.CURVE_SEED_BASE < 1_000_000


def test_a_loaded_agent_acts_deterministically_in_the_normalised_action_space(agent_dir):
    a, b = servoarena.rl.load(agent_dir), servoarena.rl.load(agent_dir)
    env = servoarena.make(ENV)
    obs, info = env.reset(seed=7)
    for _ in range(20):
        action = a(obs, info)
        assert action.shape == env.action_space.shape
        assert np.all(np.abs(action) <= 0.1 + 1e-7)
        np.testing.assert_array_equal(action, b(obs, info))
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break


def test_the_loaded_agent_is_scored_through_a_session_as_it_runs_in_process(agent_dir, server_url, token):
    agent = servoarena.rl.load(agent_dir)
    run = servoarena.evaluate(
        agent,
        ENV,
        url=server_url,
        token=token,
        controller_name="tiny ppo",
        episodes=2,
        normalize_actions=True,
        controller_card=agent.card,
    )
    assert run["run"]["controller"] == "tiny ppo" and run["run"]["controller_kind"] == "external"
    # Marked on the board as a learning agent, with the card it declared.
    assert run["run"]["learned"] and run["controller_config"]["card"] == json.loads(json.dumps(agent.card))
    assert run["controller_config"]["card"]["command"].startswith("python -m servoarena.rl --env")
    assert len(run["episodes"]) == 2
    assert_replays_in_process(agent, run)
    board = Client(server_url).request("GET", f"/v1/leaderboard?env_id={ENV}&limit=500")
    assert any(r["controller"] == "tiny ppo" and r["learned"] for r in board["runs"])
    assert not any(r["learned"] for r in board["runs"] if r["controller_kind"] == "builtin")


def test_training_from_an_agent_continues_its_model_on_a_tier(agent_dir, tmp_path):
    first = servoarena.rl.load(agent_dir)
    out = servoarena.rl.train(
        "ThreePoints-FreeCamera-Wide-v1", "ppo", out=tmp_path / "wide", steps=512, seed=4, init=agent_dir,
        eval_every=512, eval_episodes=1, progress_bar=False, overrides=TINY,
    )
    card = json.loads((out / "card.json").read_text())
    first_card = json.loads((agent_dir / "card.json").read_text())
    assert card["init"] == {"path": str(agent_dir), "env_id": ENV, "steps": 1024,
                            "command": first_card["command"], "init": None}
    assert (card["steps"], card["total_steps"]) == (512, 1536)
    assert card["total_wall_s"] > card["wall_s"] > 0
    assert f"--init {agent_dir}" in card["command"]
    # Trained further, the policy differs from the first one (same observation, another action).
    second = servoarena.rl.load(out)
    obs, info = servoarena.make("ThreePoints-FreeCamera-Wide-v1").reset(seed=7)
    assert second(obs, info).shape == (6,) and not np.array_equal(first(obs, info), second(obs, info))
    # The normalisation stays the first agent's: the trained network's inputs keep their meaning.
    np.testing.assert_array_equal(second.norm.obs_rms.mean, first.norm.obs_rms.mean)
    np.testing.assert_array_equal(second.norm.obs_rms.var, first.norm.obs_rms.var)
    # A tier whose image bounds differ (a miscalibrated camera) keeps the layout and is accepted.
    servoarena.rl.train("ThreePoints-FreeCamera-Perturbed-v1", "ppo", out=tmp_path / "perturbed", steps=512,
                        init=agent_dir, eval_every=512, eval_episodes=1, progress_bar=False, overrides=TINY)
    with pytest.raises(ValueError, match="different spaces"):
        servoarena.rl.train("FourPoints-FreeCamera-v1", "ppo", out=tmp_path / "x", steps=512, init=agent_dir,
                            progress_bar=False, overrides=TINY)
    with pytest.raises(ValueError, match="algo is 'sac' here but 'ppo'"):
        servoarena.rl.train("ThreePoints-FreeCamera-Wide-v1", "sac", out=tmp_path / "x", steps=512, init=agent_dir,
                            progress_bar=False)


def test_an_agent_with_history_acts_on_its_last_actions_as_in_training(agent_dir, tmp_path, server_url, token):
    from servoarena.rl.training import _make

    out = servoarena.rl.train(ENV, "ppo", out=tmp_path / "history", steps=512, seed=5, eval_every=512,
                              eval_episodes=1, progress_bar=False, overrides={**TINY, "env_wrapper": KEEPS_TWO})
    card = json.loads((out / "card.json").read_text())
    assert card["hyperparams"]["env_wrapper"] == KEEPS_TWO and "--hyper 'env_wrapper=" in card["command"]
    agent = servoarena.rl.load(out)
    # The training side: the policy's clipped actions appended to the observation, newest first.
    env = _make(ENV, KEEPS_TWO)
    obs, info = env.reset(seed=11)
    assert obs.shape == (12 + 12,) and not obs[12:].any()
    plain = servoarena.make(ENV)
    raw, raw_info = plain.reset(seed=11)
    actions = []
    for _ in range(4):
        # The loaded agent keeps the same history itself: its action is the model's on the
        # training-side observation.
        expected, _ = agent.model.predict(agent.norm.normalize_obs(obs), deterministic=True)
        action = agent(raw, raw_info)
        np.testing.assert_allclose(action, np.clip(expected, -1, 1) * 0.1, rtol=0, atol=1e-7)
        actions.append(np.clip(expected, -1, 1).astype(np.float32))
        obs, _, _, _, info = env.step(expected)
        raw, _, _, _, raw_info = plain.step(action)
        np.testing.assert_array_equal(obs[12:18], actions[-1])
    np.testing.assert_array_equal(obs[18:], actions[-2])
    # A reset (info["step"] == 0) clears what the agent kept: its first action is a fresh agent's.
    raw, raw_info = plain.reset(seed=11)
    np.testing.assert_array_equal(agent(raw, raw_info), servoarena.rl.load(out)(raw, raw_info))
    with pytest.raises(ValueError, match="info"):
        agent(raw)
    run = servoarena.evaluate(agent, ENV, url=server_url, token=token, controller_name="tiny ppo history",
                              episodes=2, normalize_actions=True, controller_card=agent.card)
    assert_replays_in_process(agent, run)
    # Another history changes the observation: training on from an agent without one is refused.
    with pytest.raises(ValueError, match="env_wrapper is .* here but"):
        servoarena.rl.train(ENV, "ppo", out=tmp_path / "x", steps=512, init=agent_dir, progress_bar=False,
                            overrides={**TINY, "env_wrapper": KEEPS_TWO})


def test_the_command_line_trains_sac_and_the_agent_loads(tmp_path):
    out = tmp_path / "sac"
    done = subprocess.run(
        [sys.executable, "-W", "error::RuntimeWarning", "-m", "servoarena.rl", "--env", "Sphere-FreeCamera-v1",
         "--algo", "sac", "--steps", "200", "--eval-every", "200", "--eval-episodes", "1", "--no-progress",
         "--hyper", "learning_starts=100", "--hyper", "batch_size=32", "--out", str(out)],
        capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == str(out)
    # Without the bar, each curve point is a log line.
    assert "200 steps: success 0.00" in done.stderr or "200 steps: success 1.00" in done.stderr, done.stderr
    agent = servoarena.rl.load(out)
    obs, info = servoarena.make("Sphere-FreeCamera-v1").reset(seed=1)
    assert agent(obs, info).shape == (6,)


def test_training_refuses_to_write_over_an_agent_unless_forced(agent_dir, tmp_path):
    before = (agent_dir / "model.zip").read_bytes()
    with pytest.raises(FileExistsError, match="holds an agent"):
        servoarena.rl.train(ENV, "ppo", out=agent_dir, steps=512, progress_bar=False, overrides=TINY)
    done = subprocess.run(
        [sys.executable, "-m", "servoarena.rl", "--env", ENV, "--steps", "512", "--out", str(agent_dir)],
        capture_output=True, text=True,
    )
    assert done.returncode == 2 and "holds an agent" in done.stderr and "--force" in done.stderr, done.stderr
    assert (agent_dir / "model.zip").read_bytes() == before
    # Forced, a copy of it is written over, and the card's command says so.
    copy = tmp_path / "copy"
    copy.mkdir()
    (copy / "card.json").write_text((agent_dir / "card.json").read_text())
    servoarena.rl.train(ENV, "ppo", out=copy, steps=512, eval_every=512, eval_episodes=1, progress_bar=False,
                        overrides=TINY, force=True)
    card = json.loads((copy / "card.json").read_text())
    assert card["steps"] == 512 and card["command"].endswith("--force")


def test_ppo_steps_round_up_to_whole_rollouts_and_say_so(tmp_path, capfd):
    out = servoarena.rl.train(ENV, "ppo", out=tmp_path / "rounded", steps=600, eval_every=1024, eval_episodes=1,
                              progress_bar=False, overrides=TINY)
    assert "600 steps round up to 1,024" in capfd.readouterr().err
    assert json.loads((out / "card.json").read_text())["steps"] == 1024
    # Steps that are whole rollouts, and SAC's, are taken as asked, with nothing printed.
    from servoarena.rl.training import _steps_taken

    assert _steps_taken("ppo", 1024, 2, TINY) == 1024 and _steps_taken("ppo", 20_000, 8, {}) == 32_768
    assert _steps_taken("sac", 201, 1, {}) == 201


def test_training_refuses_an_unknown_algorithm_and_seeds_among_the_curves():
    with pytest.raises(ValueError, match="algo"):
        servoarena.rl.train(ENV, "dqn", out="unused")
    with pytest.raises(ValueError, match="below 500000"):
        servoarena.rl.train(ENV, "ppo", out="unused", seed=servoarena.rl.CURVE_SEED_BASE)


def test_every_shipped_reference_agent_loads_and_acts_on_its_env():
    import pathlib

    from conftest import ROOT

    dirs = sorted(d for d in (pathlib.Path(ROOT) / "agents").iterdir() if (d / "card.json").exists())
    assert dirs, "no reference agent under agents/"
    for d in dirs:
        agent = servoarena.rl.load(d)
        assert agent.env_id == d.name
        env = servoarena.make(agent.env_id)
        obs, info = env.reset(seed=servoarena.rl.CURVE_SEED_BASE)
        action = agent(obs, info)
        assert action.shape == env.action_space.shape and np.all(np.isfinite(action))


@pytest.mark.parametrize("env_id", ["ThreePoints-FreeCamera-v1", "Sphere-FreeCamera-Perturbed-v1"])
def test_a_stock_ppo_load_in_the_cards_wrappers_replays_a_shipped_agent_exactly(env_id):
    """The card's wrappers and the saved VecNormalize are all an agent is: Stable-Baselines3's own
    ``PPO.load`` stepping ``agent.wrap(env)`` gives the agent's episode, state hash for state hash
    (on the Perturbed tier, through its action history)."""
    from pathlib import Path

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from conftest import ROOT

    d = Path(ROOT) / "agents" / env_id
    agent = servoarena.rl.load(d)
    seed = servoarena.rl.CURVE_SEED_BASE + 3
    env = servoarena.make(env_id)
    obs, info = env.reset(seed=seed)
    theirs = []
    for _ in range(60):
        obs, _, terminated, truncated, info = env.step(agent(obs, info))
        theirs.append(info["state_hash"])
        if terminated or truncated:
            break
    model = PPO.load(d / "model.zip", device="cpu")
    venv = VecNormalize.load(str(d / "vecnormalize.pkl"), DummyVecEnv([lambda: agent.wrap(servoarena.make(env_id))]))
    venv.training, venv.norm_reward = False, False
    venv.seed(seed)
    obs = venv.reset()
    stock = []
    for _ in range(len(theirs)):
        action, _ = model.predict(obs, deterministic=True)
        obs, _, done, infos = venv.step(action)
        stock.append(infos[0]["state_hash"])
        if done[0]:
            break
    assert stock == theirs
