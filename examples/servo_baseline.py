"""An agent against the classics on the same seeds: a built-in servo law (s_sp, T-RO 2011) and a
random agent on ThreePoints-Arm-v1, in-process, with the env's own scoring.

    pip install ./clients/python && python examples/servo_baseline.py [ENV_ID] [EPISODES]
"""

import sys

import numpy as np

import servoarena


def evaluate(env, policy, seeds):
    """Success rate, mean steps of the successes and mean return over the seeds."""
    successes, steps, returns = 0, [], []
    for seed in seeds:
        obs, info = env.reset(seed=seed)
        total = 0.0
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs, info))
            total += reward
            if terminated or truncated:
                break
        successes += info["is_success"]
        if info["is_success"]:
            steps.append(info["step"])
        returns.append(total)
    return successes / len(seeds), (np.mean(steps) if steps else float("nan")), np.mean(returns)


def main():
    env_id = sys.argv[1] if len(sys.argv) > 1 else "ThreePoints-Arm-v1"
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    env = servoarena.make(env_id)
    seeds = range(episodes)
    env.action_space.seed(0)
    policies = {
        "law (default for the env's feature)": servoarena.baseline("default", env),
        "random agent": lambda obs, info: 0.1 * env.action_space.sample(),
    }
    print(f"{env_id}, seeds 0..{episodes - 1}")
    for name, policy in policies.items():
        rate, steps, ret = evaluate(env, policy, seeds)
        print(f"  {name:38s} success {rate:4.0%}  steps {steps:6.1f}  return {ret:9.2f}")
    env.close()


if __name__ == "__main__":
    main()
