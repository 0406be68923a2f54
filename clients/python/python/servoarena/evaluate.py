"""Scored evaluations on a servoarena server: the server picks every episode's seed and keeps the
score, the client only sends actions. The run lands on the server's leaderboard when the last
episode ends; an evaluation abandoned half-way stores nothing. An envelope evaluation runs the
suite at every point of a base id's robustness envelope, and stores one run per point."""

import json

from ._native import action_vector
from ._native import envelope_points as _envelope_points
from .client import Client, RemoteError, _info, _obs
from .policy import as_policy


def evaluate(
    policy,
    env_id,
    *,
    url,
    token,
    controller_name,
    suite="public",
    episodes=100,
    normalize_actions=True,
    on_reset=None,
    controller_card=None,
    envelope=None,
):
    """Runs ``policy(obs, info) -> action`` (or ``policy(obs)``: see ``as_policy``) through
    ``episodes`` episodes of ``env_id``'s suite (``"public"`` or ``"hidden"``) on the server at
    ``url``, with the bearer ``token`` that ``servoarena token create`` printed, and returns the
    stored run as ``GET /v1/runs/{id}`` gives it (``run``, ``controller_config``, ``episodes``).

    Actions are in [-1, 1], scaled by the action bounds as the envs scale them by default, or in the
    env's physical units with ``normalize_actions=False``, read as the envs read them (a 1-D array
    or sequence of numbers; the server clips and flags them).
    ``controller_card`` (a JSON-able dict of at most 16 KiB, e.g. a reference agent's
    ``agent.card``) is kept with the run as what the client declares of its controller; with
    ``"kind": "learned"`` the board marks the run as a learning agent's.
    ``on_reset(episode, seed, obs, info)`` is called when each episode starts (``seed`` is None on
    the hidden suite). An exception from the policy abandons the evaluation (nothing is stored).

    ``envelope`` (a list of axis names, ``[]`` for all six) runs a robustness envelope of the base
    id ``env_id`` instead: the public suite's ``episodes`` at every point of those axes, in the
    order ``envelope_points`` gives (``episode`` counts over all of them). It returns the stored
    runs by point, each as ``GET /v1/runs/{id}`` gives it.
    """
    act = as_policy(policy)
    client = Client(url, token=token)
    try:
        created = client.request(
            "POST",
            "/v1/evaluations",
            {
                "env_id": env_id,
                "suite": suite,
                "controller_name": controller_name,
                "episodes": episodes,
                **({} if controller_card is None else {"controller_card": controller_card}),
                **({} if envelope is None else {"envelope": {"axes": list(envelope)}}),
            },
        )
    except BaseException:
        client.close()
        raise
    path = f"/v1/evaluations/{created['evaluation_id']}"
    scale = [float(h) for h in created["action_space"]["high"]] if normalize_actions else None
    keep = False
    try:
        for _ in range(created["episodes"]):
            r = client.request("POST", f"{path}/reset")
            obs, info = _obs(r["obs"]), _info(r["info"])
            if on_reset is not None:
                on_reset(r["episode"], r["seed"], obs, info)
            while True:
                # Read as the envs read actions, so that an evaluation takes what they take.
                a = action_vector(act(obs, info), scale)
                s = client.request("POST", f"{path}/step", {"action": a})
                obs, info = _obs(s["obs"]), _info(s["info"])
                if s["terminated"] or s["truncated"]:
                    break
        status = client.request("GET", path)
        if status["run_id"] is None:
            keep = True  # the server holds the results and retries the write on GET
            raise RuntimeError("the evaluation finished but the server could not store the run; retry GET " + path)
        if envelope is not None:
            return {point: client.request("GET", f"/v1/runs/{i}") for point, i in status["run_ids"].items()}
        return client.request("GET", f"/v1/runs/{status['run_id']}")
    finally:
        # Done or abandoned, the evaluation's session is closed (an abandoned one stores nothing).
        try:
            if not keep:
                client.request("DELETE", path)
        except RemoteError:
            pass
        client.close()


def envelope_points(env_id, axes=()):
    """The points of base id ``env_id``'s robustness envelope on ``axes`` (all six when empty), in
    the order an envelope evaluation runs them: ``[(point, config)]``, where ``point`` is the name
    runs store (``"base"``, ``"latency=2"``) and ``servoarena.make(env_id, **config)`` makes its env."""
    return [(point, json.loads(config)) for point, config in _envelope_points(env_id, list(axes))]
