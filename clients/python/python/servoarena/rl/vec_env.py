"""servoarena's native vector env behind Stable-Baselines3's ``VecEnv`` API: one Rust call steps
every member, where ``DummyVecEnv`` steps them one by one from Python. Its episodes are
``DummyVecEnv``'s over ``servoarena.make`` in the card's wrappers exactly (member i reset with
seed + i, a finished episode reset within the step that ended it, its last observation in the
info as ``terminal_observation``), so a training run is the same run on either, only faster."""

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

import servoarena

from .wrappers import HISTORY, SCALE, History, entries, scaled, wrap


class _Scale:
    """``ScaleAction`` over the members."""

    def __init__(self, n, act_dim, scale):
        self.scale = float(scale)

    def act(self, actions):
        return scaled(actions, self.scale)

    def observe(self, i, obs):
        return obs

    def clear(self, i):
        pass


class _History:
    """``ActionHistory`` over the members: one ``History`` each."""

    def __init__(self, n, act_dim, k):
        self.members = [History(int(k), act_dim) for _ in range(n)]

    def act(self, actions):
        for h, a in zip(self.members, actions):
            h.push(a)
        return actions

    def observe(self, i, obs):
        return self.members[i].observe(obs)

    def clear(self, i):
        self.members[i].clear()


_MEMBERWISE = {SCALE: _Scale, HISTORY: _History}


class NativeVecEnv(VecEnv):
    """``n_envs`` members of ``env_id`` (``config`` as ``servoarena.make`` takes it) on the
    native vector env, ``num_threads`` as ``servoarena.make_vec`` takes it, each in the wrappers
    of ``env_wrapper`` (``ScaleAction`` and ``ActionHistory``, applied member by member with
    their own code; another wrapper is refused: train it on ``DummyVecEnv``)."""

    def __init__(self, env_id, n_envs, env_wrapper=(), num_threads=None, **config):
        stages = []
        act_dim = None
        one = servoarena.make(env_id, **config)
        try:
            act_dim = one.action_space.shape[0]
            # The spaces as the card's wrappers make them.
            wrapped = wrap(one, env_wrapper)
            spaces = wrapped.observation_space, wrapped.action_space
        finally:
            one.close()
        for name, kwargs in entries(env_wrapper):
            if name not in _MEMBERWISE:
                raise ValueError(f"the native vector env applies {sorted(_MEMBERWISE)}, not {name}: use DummyVecEnv")
            stages.append(_MEMBERWISE[name](n_envs, act_dim, **kwargs))
        self.venv = servoarena.make_vec(env_id, n_envs, autoreset_mode="same_step", num_threads=num_threads, **config)
        super().__init__(n_envs, *spaces)
        self.env_id = env_id
        self._stages = stages
        self._actions = None

    def _observe(self, obs, ended=()):
        """The members' observations through the wrappers, innermost first; ``ended`` members'
        wrappers are cleared first (their episode was reset)."""
        for st in self._stages:
            for i in ended:
                st.clear(i)
        if not self._stages:
            return obs
        out = [obs[i] for i in range(self.num_envs)]
        for st in self._stages:
            out = [st.observe(i, o) for i, o in enumerate(out)]
        return np.stack(out)

    def reset(self):
        seeds = self._seeds
        if any(s is not None for s in seeds):
            # SB3 seeds member i with seed + i, as the native reset does from one seed.
            if seeds != [seeds[0] + i for i in range(self.num_envs)]:
                raise ValueError(f"the members' seeds must be consecutive, got {seeds}")
            obs, infos = self.venv.reset(seed=int(seeds[0]))
        else:
            obs, infos = self.venv.reset()
        self.reset_infos = [{"is_success": bool(s)} for s in infos["is_success"]]
        self._reset_seeds()
        self._reset_options()
        return self._observe(obs, ended=range(self.num_envs))

    def step_async(self, actions):
        self._actions = actions

    def step_wait(self):
        # The policy's action through the wrappers, outermost first, as a wrapped env takes it.
        actions = self._actions
        for st in reversed(self._stages):
            actions = st.act(actions)
        obs, rewards, terminated, truncated, infos = self.venv.step(np.asarray(actions, np.float32))
        dones = terminated | truncated
        ended = np.flatnonzero(dones)
        out = []
        final = infos.get("final_info", {})
        for i in range(self.num_envs):
            info = {"TimeLimit.truncated": bool(truncated[i] and not terminated[i])}
            if dones[i]:
                # The episode's last observation, seen through its wrappers before they clear.
                last = infos["final_obs"][i]
                for st in self._stages:
                    last = st.observe(i, last)
                info["terminal_observation"] = last
                info["is_success"] = bool(final["is_success"][i])
            out.append(info)
        # DummyVecEnv's buffers: float32 rewards, bool dones, fresh arrays.
        return self._observe(obs, ended), rewards.astype(np.float32), dones, out

    def close(self):
        self.venv.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.venv, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name, value, indices=None):
        raise AttributeError("the members of a native vector env share their attributes")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        raise AttributeError("the members of a native vector env have no methods of their own")

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._get_indices(indices))
