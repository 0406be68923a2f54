"""``python -m servoarena.cluster.train --env ID --env-runners N --envs-per-runner M --iterations K
--out DIR [--address ADDR]``: RLlib's PPO on a Ray cluster (``--address``, else a local Ray)."""

import argparse
import json


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m servoarena.cluster.train", description=__doc__.split(":")[1].strip())
    p.add_argument("--env", required=True, help="a servoarena env id")
    p.add_argument("--env-runners", type=int, default=2, help="RLlib env runners, one CPU each")
    p.add_argument("--envs-per-runner", type=int, default=8, help="members of each runner's vector env")
    p.add_argument("--iterations", type=int, default=10)
    p.add_argument("--train-batch", type=int, default=4000, help="env steps per iteration")
    p.add_argument("--minibatch", type=int, default=128, help="env steps per SGD minibatch")
    p.add_argument("--epochs", type=int, default=10, help="passes over each iteration's batch")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--address", default=None, help="a running Ray cluster (ray.init's address)")
    p.add_argument("--out", required=True, help="where the checkpoint goes")
    a = p.parse_args(argv)

    import ray

    ray.init(address=a.address)
    from .rllib import train

    train(
        a.env,
        iterations=a.iterations,
        out=a.out,
        log=lambda row: print(json.dumps(row), flush=True),
        env_runners=a.env_runners,
        envs_per_runner=a.envs_per_runner,
        seed=a.seed,
        train_batch=a.train_batch,
        minibatch=a.minibatch,
        epochs=a.epochs,
    )


if __name__ == "__main__":
    main()
