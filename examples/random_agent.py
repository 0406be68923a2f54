"""A random agent on a servoarena env, in-process, through gymnasium.make.

    pip install ./clients/python && python examples/random_agent.py [ENV_ID] [EPISODES]
"""

import sys

import gymnasium

import servoarena  # noqa: F401  (registers servoarena/<env id>)


def main():
    env_id = sys.argv[1] if len(sys.argv) > 1 else "ThreePoints-Arm-v1"
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    env = gymnasium.make(f"servoarena/{env_id}")
    env.action_space.seed(0)
    for episode in range(episodes):
        obs, info = env.reset(seed=episode)
        total, steps = 0.0, 0
        while True:
            # Small random twists: a tenth of the bounds.
            obs, reward, terminated, truncated, info = env.step(0.1 * env.action_space.sample())
            total += reward
            steps += 1
            if terminated or truncated:
                break
        print(f"episode {episode}: {steps} steps, return {total:.2f}, ended by {info['reason']}")
    env.close()


if __name__ == "__main__":
    main()
