"""The gymnasium VectorEnv of servoarena: n envs stepped together in-process (members in
parallel, the GIL released) or by the server's batch API, in any of gymnasium's autoreset modes."""

import json

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from ._native import MAX_MEMBERS, NativeVectorEnv, action_rows
from .env import _check_seed, _closed, action_space, observation_space

_MODES = {
    "next_step": AutoresetMode.NEXT_STEP,
    "same_step": AutoresetMode.SAME_STEP,
    "disabled": AutoresetMode.DISABLED,
}


class _NativeBackend:
    def __init__(self, env_id, n, mode, config):
        self.native = NativeVectorEnv(env_id, n, mode, json.dumps(config) if config else None)
        self.step = self.native.step
        self.spec_hash = self.native.spec_hash
        self.observation_bounds = self.native.observation_bounds
        self.action_bounds = self.native.action_bounds

    def reset(self, seeds, seed, options, mask):
        return self.native.reset(seeds, seed, json.dumps(options) if options else None, mask)

    def close(self):
        self.native.close()


class ServoArenaVectorEnv(gymnasium.vector.VectorEnv):
    """``num_envs`` copies of one env id. ``autoreset_mode`` is gymnasium's: ``next_step``
    (default: the step after an episode ends resets that member, ignoring its action, with
    reward 0), ``same_step`` (it is reset within the step that ended it; ``final_obs`` and
    ``final_info`` are in the infos) or ``disabled`` (reset members with
    ``reset(options={"reset_mask": mask})``). ``url=None`` steps in-process; a URL uses the
    server's /v1/batches. Actions are normalised to [-1, 1] by default, as in ``ServoArenaEnv``.
    In-process, the members step in chunks on ``num_threads`` threads (default: one per core;
    EnvPool's argument), the caller's included; a chunk that a busy core's thread has not
    started when the caller's is done, the caller steps too. ``keep_warm=True`` (default) keeps
    the other threads awake for 0.3 ms after each step (spinning briefly, then yielding their
    core), so that back-to-back steps do not wait for a thread to wake; ``keep_warm=False``
    lets them sleep after each step (for many vector envs sharing a machine).
    """

    # Closed until the constructor finishes: gymnasium's __del__ closes an env whose constructor raised.
    _closed = True

    def __init__(
        self,
        env_id,
        num_envs=1,
        autoreset_mode="next_step",
        url=None,
        normalize_actions=True,
        keep_warm=True,
        num_threads=None,
        **config,
    ):
        if isinstance(autoreset_mode, AutoresetMode):
            mode = next(k for k, m in _MODES.items() if m == autoreset_mode)
        else:
            mode = str(autoreset_mode)
        if mode not in _MODES:
            raise ValueError(f"autoreset_mode must be one of {sorted(_MODES)}, got {autoreset_mode!r}")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs is an int, got {type(num_envs).__name__}")
        if not 1 <= num_envs <= MAX_MEMBERS:
            raise ValueError(f"num_envs must be in 1..={MAX_MEMBERS}, got {num_envs}")
        num_envs = int(num_envs)
        if url is not None and num_threads is not None:
            raise ValueError("num_threads applies in-process; a server steps its batches on its own threads (serve --batch-threads)")
        if url is None:
            self._backend = _NativeBackend(env_id, num_envs, mode, config)
        else:
            from .client import HttpBatch

            self._backend = HttpBatch(url, env_id, num_envs, mode, config)
        try:
            self._setup(env_id, num_envs, mode, url, normalize_actions, keep_warm, num_threads)
        except BaseException:
            # Nothing is left behind: a remote batch ends with the failed construction.
            self._backend.close()
            raise

    def _setup(self, env_id, num_envs, mode, url, normalize_actions, keep_warm, num_threads):
        low, high = self._backend.observation_bounds()
        bounds, self.spec_hash = self._backend.action_bounds(), self._backend.spec_hash()
        self.env_id, self.url, self.num_envs = env_id, url, num_envs
        self.metadata = {"autoreset_mode": _MODES[mode], "render_modes": []}
        self._bounds = np.array(bounds, dtype=np.float64)
        self.normalize_actions = normalize_actions
        if url is None:
            self._backend.native.set_action_scale(self._bounds.tolist() if normalize_actions else None)
            self._backend.native.set_keep_warm(bool(keep_warm))
            if num_threads is not None:
                if isinstance(num_threads, bool) or not isinstance(num_threads, (int, np.integer)) or num_threads < 1:
                    raise ValueError(f"num_threads is a positive int, got {num_threads!r}")
                self._backend.native.set_num_threads(int(num_threads))
        self.num_threads = self._backend.native.num_threads if url is None else None
        self.single_observation_space = observation_space(low, high)
        self.single_action_space = action_space(self._bounds, normalize_actions)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._closed = False
        if url is None:
            # Bound straight to the native method, which scales normalised actions and batches
            # the infos itself: no Python frame between step and Rust.
            self.step = self._backend.native.step

    def _infos(self, infos):
        """The native backend batches infos itself; the server's come per member."""
        if isinstance(infos, dict):
            return infos
        batched = {}
        for i, info in enumerate(infos):
            if info is not None:
                batched = self._add_info(batched, info, i)
        return batched

    def reset(self, *, seed=None, options=None):
        """``seed``: an int (member i gets seed + i) or a list of one int per member; without one
        each member continues its RNG. ``options["reset_mask"]`` resets only the selected members."""
        if self._closed:
            raise _closed()
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is not None:
            # As gymnasium's own vector envs take it: a bool array, one per member.
            m = np.asarray(mask)
            if m.dtype != np.bool_ or m.shape != (self.num_envs,):
                raise ValueError(f"reset_mask is a bool array of shape ({self.num_envs},), got {m.dtype} {m.shape}")
            mask = m.tolist()
        seeds, one = None, None
        if isinstance(seed, (list, tuple, np.ndarray)):
            if len(seed) != self.num_envs:
                raise ValueError(f"a seed list needs {self.num_envs} integers")
            seeds = [_check_seed(s) for s in seed]
            if any(s is None for s in seeds):
                raise ValueError(f"a seed list needs {self.num_envs} integers")
        else:
            one = _check_seed(seed, self.num_envs)
        obs, infos = self._backend.reset(seeds, one, options, mask)
        if one is not None:
            super().reset(seed=one)
        return obs, self._infos(infos)

    def step(self, actions):
        """The server's batch step (in-process, ``__init__`` binds the native step instead)."""
        if self._closed:
            raise _closed()
        a = action_rows(actions, self._bounds.tolist() if self.normalize_actions else None)
        obs, rewards, terminated, truncated, infos = self._backend.step(a)
        return (
            obs,
            np.asarray(rewards, dtype=np.float64),
            np.asarray(terminated, dtype=np.bool_),
            np.asarray(truncated, dtype=np.bool_),
            self._infos(infos),
        )

    def close_extras(self, **kwargs):
        if not self._closed:
            self._closed = True
            self._backend.close()


def make_vec(env_id, num_envs=1, **kwargs):
    """gymnasium's ``vector_entry_point``: ``gymnasium.make_vec("servoarena/<id>", n)``."""
    return ServoArenaVectorEnv(env_id, num_envs=num_envs, **kwargs)
