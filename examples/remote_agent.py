"""An agent stepping envs on a servoarena server over HTTP: a proportional law that sees only
the observation vector (s = O/R and s* of a ball; T-RO 2009 eq. (7): with no rotation,
s_dot = -v / R, so v = lambda R (s - s*) makes the error decay as exp(-lambda t)).

    cargo run --release -- serve        # in one shell
    python examples/remote_agent.py [URL] [EPISODES]
"""

import sys

import numpy as np

import servoarena


def main():
    url = sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8000"
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    env = servoarena.remote(url, "Sphere-FreeCamera-v1", normalize_actions=False)
    radius = env.spec_json["target"]["radius"]
    gain = 2.0
    for seed in range(episodes):
        obs, info = env.reset(seed=seed)
        while True:
            s, s_star = obs[:3].astype(np.float64), obs[3:6].astype(np.float64)
            action = np.concatenate([gain * radius * (s - s_star), np.zeros(3)])
            obs, reward, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
        print(f"episode {seed}: {info['step']} steps, ended by {info['reason']}")
    env.close()


if __name__ == "__main__":
    main()
