"""``python -m servoarena.rl --env ID --algo {ppo,sac} --steps N --out DIR``: see
``servoarena.rl.training.main``."""

from servoarena.rl.training import main

if __name__ == "__main__":
    main()
