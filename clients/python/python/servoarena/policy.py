"""One way to call a policy: ``policy(obs, info) -> action``, as the built-in laws, loaded agents,
``evaluate`` and the cluster's rollouts call it. A callable that takes the observation alone (a
lambda, a model's ``predict`` bound to defaults) is adapted here, and nowhere else."""

import inspect


def as_policy(policy):
    """``policy`` as ``(obs, info) -> action``: as it is where it takes two positional arguments
    (or its signature cannot be read), wrapped where it takes one."""
    if not callable(policy):
        raise TypeError(f"a policy is a callable policy(obs, info) -> action, not {policy!r}")
    try:
        signature = inspect.signature(policy)
    except (TypeError, ValueError):
        return policy
    try:
        signature.bind(None, None)
        return policy
    except TypeError:
        pass
    try:
        signature.bind(None)
    except TypeError:
        raise TypeError(f"a policy takes (obs, info) or (obs), not {signature}") from None
    return lambda obs, info: policy(obs)
