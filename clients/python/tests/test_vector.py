"""Vector envs in gymnasium's three autoreset modes, in-process and on the server's batch API,
step for step against gymnasium's own SyncVectorEnv over the single env: the reference of what
gymnasium documents (the reset step in next_step, final_obs / final_info in same_step,
reset_mask in disabled)."""

import os

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import servoarena
from conftest import same

MODES = ["next_step", "same_step", "disabled"]
GYM_MODE = {
    "next_step": AutoresetMode.NEXT_STEP,
    "same_step": AutoresetMode.SAME_STEP,
    "disabled": AutoresetMode.DISABLED,
}
# Short episodes of the arm end together (time limit); large random twists on the free camera
# lose the target at different steps. Either way members are reset within the test.
CASES = {
    "arm_time_limit": ("Sphere-Arm-v1", {"max_steps": 7}, 0.2),
    "free_camera_target_lost": ("ThreePoints-FreeCamera-v1", {"max_steps": 30}, 1.0),
}


def reference(env_id, n, mode, config):
    return SyncVectorEnv(
        [lambda: servoarena.make(env_id, **config) for _ in range(n)],
        autoreset_mode=GYM_MODE[mode],
    )


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("remote", [False, True], ids=["in_process", "remote"])
@pytest.mark.parametrize("mode", MODES)
def test_each_autoreset_mode_matches_gymnasiums_sync_vector_env(server_url, mode, remote, case):
    (env_id, config, scale), n = CASES[case], 3
    ours = servoarena.make_vec(env_id, n, autoreset_mode=mode, url=server_url if remote else None, **config)
    ref = reference(env_id, n, mode, config)
    assert ours.metadata["autoreset_mode"] == GYM_MODE[mode]
    assert ours.observation_space == ref.observation_space and ours.action_space == ref.action_space
    a, ia = ours.reset(seed=10)
    b, ib = ref.reset(seed=10)
    assert a.tobytes() == b.tobytes()
    assert same(ia, ib)
    rng = np.random.default_rng(0)
    ended_seen = 0
    for t in range(40):
        actions = rng.uniform(-scale, scale, size=ours.action_space.shape).astype(np.float32)
        ra, rb = ours.step(actions), ref.step(actions)
        for x, y in zip(ra[:4], rb[:4]):
            assert same(x, y), t
        assert same(ra[4], rb[4]), t
        done = ra[2] | ra[3]
        ended_seen += int(done.sum())
        if mode == "same_step" and done.any():
            assert "final_obs" in ra[4] and "final_info" in ra[4]
            assert ra[4]["_final_obs"].tolist() == done.tolist()
        if mode == "disabled" and done.any():
            # Stepping an ended member is refused until a masked reset selects it.
            with pytest.raises(RuntimeError):
                ours.step(actions)
            a, ia = ours.reset(options={"reset_mask": done})
            b, ib = ref.reset(options={"reset_mask": done})
            assert a.tobytes() == b.tobytes()
            assert same(ia, ib)
    # Every member ended at least once, so each mode's reset path ran.
    assert ended_seen >= n
    ours.close()
    ours.close()
    ref.close()


@pytest.mark.parametrize("other", [{"keep_warm": False}, {"num_threads": 1}, {"num_threads": 64}])
def test_keep_warm_and_num_threads_step_the_same(other):
    # The schedules (workers kept awake or parked, one thread or all) change timing, not results.
    warm = servoarena.make_vec("Sphere-ArmDynamic-v1", 4, autoreset_mode="same_step", max_steps=7)
    cold = servoarena.make_vec("Sphere-ArmDynamic-v1", 4, autoreset_mode="same_step", max_steps=7, **other)
    if "num_threads" in other:
        # Capped at the cores (and the caller's own thread at least).
        assert cold.num_threads == min(other["num_threads"], os.cpu_count()) and warm.num_threads == os.cpu_count()
    a, ia = warm.reset(seed=3)
    b, ib = cold.reset(seed=3)
    assert a.tobytes() == b.tobytes() and same(ia, ib)
    rng = np.random.default_rng(1)
    ended = 0
    for t in range(20):
        actions = rng.uniform(-0.3, 0.3, size=warm.action_space.shape).astype(np.float32)
        ra, rb = warm.step(actions), cold.step(actions)
        for x, y in zip(ra, rb):
            assert same(x, y), t
        ended += int((ra[2] | ra[3]).sum())
    # Every member ended (and was reset within its step) at least once under both schedules.
    assert ended >= 4
    warm.close()
    cold.close()


def test_next_step_gives_the_reset_step_with_reward_zero():
    v = servoarena.make_vec("Sphere-FreeCamera-v1", 2, max_steps=3)
    v.reset(seed=0)
    for _ in range(3):
        _, _, _, truncated, _ = v.step(np.zeros((2, 6), dtype=np.float32))
    assert truncated.all()
    obs, rewards, terminated, truncated, infos = v.step(np.ones((2, 6), dtype=np.float32))
    assert (rewards == 0).all() and not terminated.any() and not truncated.any()
    assert (infos["step"] == 0).all()
    v.close()


def test_gymnasium_make_vec_uses_the_vector_entry_point():
    v = gymnasium.make_vec("servoarena/ThreePoints-ArmDynamic-v1", num_envs=4)
    assert isinstance(v.unwrapped, servoarena.ServoArenaVectorEnv)
    obs, _ = v.reset(seed=0)
    assert obs.shape == (4, v.single_observation_space.shape[0]) and obs.dtype == np.float32
    assert v.observation_space.contains(obs)
    v.close()


def test_bad_vector_input_is_refused():
    for bad in (0, -1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="num_threads"):
            servoarena.make_vec("Sphere-FreeCamera-v1", 2, num_threads=bad)
    v = servoarena.make_vec("Sphere-FreeCamera-v1", 2)
    with pytest.raises(RuntimeError):
        v.step(np.zeros((2, 6)))
    v.reset(seed=0)
    with pytest.raises(ValueError):
        v.step(np.zeros((3, 6)))
    # A member's action of the wrong length is refused, not cut to the bounds' length.
    for width in (5, 7):
        for dtype in (np.float32, np.float64):
            with pytest.raises(ValueError, match="6 numbers expected"):
                v.step(np.zeros((2, width), dtype=dtype))
    _, _, _, _, info = v.step(np.zeros((2, 6), dtype=np.float32))
    assert list(info["step"]) == [1, 1]
    with pytest.raises(ValueError):
        v.reset(seed=[1])
    with pytest.raises(ValueError):
        servoarena.make_vec("Sphere-FreeCamera-v1", 2, autoreset_mode="sometimes")
    v.close()


def _arrays(info, path=()):
    for key, value in info.items():
        if isinstance(value, dict):
            yield from _arrays(value, path + (key,))
        else:
            yield path + (key,), value


def test_step_infos_share_only_read_only_arrays():
    # What is the same at every step (the all-true masks, the spec-hash column, a column of
    # None) is one array shared by the steps' infos, read-only; every other array is fresh.
    v = servoarena.make_vec("Sphere-Arm-v1", 2)
    v.reset(seed=0)
    a = np.zeros((2, 6), dtype=np.float32)
    first, second = dict(_arrays(v.step(a)[4])), dict(_arrays(v.step(a)[4]))
    assert first.keys() == second.keys()
    shared = {p for p in first if first[p] is second[p]}
    assert ("_e2",) in shared and ("spec_hash",) in shared and ("arm", "_q") in shared
    assert ("e2",) not in shared and ("arm", "q") not in shared and ("state_hash",) not in shared
    for p, x in first.items():
        assert x.flags.writeable == (p not in shared), p
    with pytest.raises(ValueError, match="read-only"):
        first[("_e2",)][0] = False
    assert second[("_e2",)].all()
    v.close()


def test_actions_as_lists_step_as_arrays():
    envs = [servoarena.make_vec("Sphere-ArmDynamic-v1", 2) for _ in range(3)]
    for v in envs:
        v.reset(seed=5)
    a = [[0.1, -0.2, 0.3, 0.0, 0.05, -0.1], [0.0, 0.2, -0.1, 0.1, 0.0, 0.0]]
    steps = [envs[0].step(a), envs[1].step(np.array(a)), envs[2].step(np.array(a, dtype=np.float32))]
    # float32 rounds the actions: only the two float64 readings must agree bit for bit.
    assert all(same(x, y) for x, y in zip(steps[0], steps[1]))
    assert steps[2][4]["step"].tolist() == [1, 1]
    with pytest.raises(ValueError, match="n x k array"):
        envs[0].step([0.1] * 6)
    with pytest.raises(ValueError, match="n x k array"):
        envs[0].step([["a"] * 6] * 2)
    for v in envs:
        v.close()


def test_vector_steps_beside_a_busy_python_thread():
    # The in-process step takes the GIL back while its members step (to make its arrays): a
    # Python thread busy meanwhile may slow it, but neither blocks it nor changes its results.
    import threading

    def run():
        v = servoarena.make_vec("Sphere-Arm-v1", 4, autoreset_mode="same_step", max_steps=5)
        out = [v.reset(seed=2)]
        rng = np.random.default_rng(4)
        for _ in range(12):
            out.append(v.step(rng.uniform(-0.5, 0.5, size=v.action_space.shape).astype(np.float32)))
        v.close()
        return out

    stop = threading.Event()

    def busy():
        x = 0
        while not stop.is_set():
            x += 1

    t = threading.Thread(target=busy)
    t.start()
    try:
        beside = run()
    finally:
        stop.set()
        t.join()
    alone = run()
    assert all(same(x, y) for a, b in zip(beside, alone) for x, y in zip(a, b))
