import gymnasium as gym
import numpy as np
import pytest
import torch

import visgail
from visgail.learn.nets import FlatEncoder, ImageEncoder, Policy
from visgail.learn.onpolicy import make_sync_vec
from visgail.learn.rollout import RolloutBatch, batch_values, collect_rollout, start_rollout

MAX_STEPS = 12


pytestmark = pytest.mark.usefixtures("one_thread")


def _maze(num_envs: int = 4):
    # Goal0 at (5, 5), agent spawned within 2 of it, 12-step cap: both ways of ending occur.
    return gym.make_vec(
        visgail.GAMES[1],
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        obs_type="image",
        action_type="continuous",
        max_steps=MAX_STEPS,
        goal_pos=(5, 5),
        spawn_radius=2,
    )


@pytest.fixture(scope="module")
def maze_batches():
    torch.manual_seed(1)
    policy = Policy(ImageEncoder(), discrete=False, log_std_init=0.5)
    venv = _maze()
    gen = torch.Generator().manual_seed(1)
    state = start_rollout(venv, 1)
    first, state = collect_rollout(policy, venv, 16, state=state, generator=gen)
    second, state = collect_rollout(policy, venv, 16, state=state, generator=gen)
    venv.close()
    return policy, first, second, state


def test_maze_rollout_shapes_and_dtypes(maze_batches):
    policy, batch, _, state = maze_batches
    assert batch.obs.shape == (16, 4, 53, 53, 3) and batch.obs.dtype == np.uint8
    assert batch.actions.shape == (16, 4, 2) and batch.actions.dtype == np.float32
    assert batch.log_probs.shape == (16, 4) and batch.log_probs.dtype == np.float32
    for arr in (batch.rewards, batch.terminated, batch.truncated):
        assert arr.shape == (16, 4)
    assert batch.next_obs.shape == (4, 53, 53, 3)
    k = int(batch.dones.sum())
    assert batch.final_obs.shape == (k, 53, 53, 3) and batch.final_index.shape == (k, 2)
    assert state.obs.shape == (4, 53, 53, 3) and state.episode_lengths.shape == (4,)


def test_maze_rollout_stores_unclipped_actions_and_their_log_probs(maze_batches):
    policy, batch, _, _ = maze_batches
    assert (np.abs(batch.actions) > 1).any()
    obs = torch.as_tensor(batch.obs.reshape(-1, 53, 53, 3))
    with torch.no_grad():
        logp = policy(obs).log_prob(torch.as_tensor(batch.actions.reshape(-1, 2)))
    np.testing.assert_allclose(batch.log_probs.reshape(-1), logp.numpy(), rtol=1e-5, atol=1e-5)


def test_maze_episode_stats_agree_with_env(maze_batches):
    _, first, second, _ = maze_batches
    for batch in (first, second):
        np.testing.assert_array_equal(batch.final_index, np.argwhere(batch.dones))
        assert not (batch.terminated & batch.truncated).any()
        np.testing.assert_array_equal(batch.rewards, batch.terminated.astype(float))
        t, n = batch.final_index.T
        np.testing.assert_array_equal(batch.episode_terminated, batch.terminated[t, n])
        # Success ends an episode (terminated); the cap ends the rest (truncated).
        np.testing.assert_array_equal(batch.episode_successes, batch.episode_terminated)
        np.testing.assert_array_equal(batch.episode_returns, batch.episode_terminated.astype(float))
        assert (batch.episode_lengths[~batch.episode_terminated] == MAX_STEPS).all()
        assert (batch.episode_lengths[batch.episode_terminated] < MAX_STEPS).all()
    assert first.terminated.any() and first.truncated.any()
    assert second.terminated.any() and second.truncated.any()
    # Episodes spanning both calls count whole: every env's first end in the second batch
    # comes 16 - (last end in the first) + (t + 1) steps after that episode began.
    for n in range(4):
        last = np.nonzero(first.dones[:, n])[0].max()
        t2 = np.nonzero(second.dones[:, n])[0].min()
        k = np.nonzero((second.final_index == [t2, n]).all(1))[0][0]
        assert second.episode_lengths[k] == 16 - (last + 1) + (t2 + 1)


def test_maze_rollout_replays_in_a_fresh_env(maze_batches):
    _, first, second, _ = maze_batches
    venv = _maze()
    obs, _ = venv.reset(seed=1)
    finals = []
    for batch in (first, second):
        for t in range(batch.num_steps):
            np.testing.assert_array_equal(batch.obs[t], obs)
            obs, _, term, trunc, info = venv.step(np.clip(batch.actions[t], -1, 1))
            np.testing.assert_array_equal(term, batch.terminated[t])
            np.testing.assert_array_equal(trunc, batch.truncated[t])
            if "final_obs" in info:
                finals.extend(info["final_obs"][info["_final_obs"]])
        np.testing.assert_array_equal(batch.next_obs, obs)
    np.testing.assert_array_equal(np.stack(finals), np.concatenate([first.final_obs, second.final_obs]))
    venv.close()


@pytest.fixture(scope="module")
def cartpole_batch() -> RolloutBatch:
    torch.manual_seed(0)
    policy = Policy(FlatEncoder(4), discrete=True, act_dim=2)
    venv = make_sync_vec("CartPole-v1", 3)
    batch, _ = collect_rollout(
        policy, venv, 60, state=start_rollout(venv, 0), generator=torch.Generator().manual_seed(0)
    )
    venv.close()
    return batch


def test_cartpole_rollout(cartpole_batch):
    batch = cartpole_batch
    assert batch.actions.shape == (60, 3) and batch.actions.dtype == np.int64
    assert set(np.unique(batch.actions)) <= {0, 1}
    assert batch.episode_successes is None  # CartPole reports no success
    assert len(batch.episode_lengths) == batch.terminated.sum() > 0
    np.testing.assert_array_equal(batch.episode_returns, batch.episode_lengths)
    # A random CartPole episode ends because the pole fell or the cart left the track.
    x, angle = batch.final_obs[:, 0], batch.final_obs[:, 2]
    assert ((np.abs(angle) > 0.2094) | (np.abs(x) > 2.4)).all()


def test_batch_values_bootstrap_from_the_right_states(cartpole_batch):
    batch = cartpole_batch

    def value(obs):
        return obs[:, 0] * 10 + obs[:, 2]

    def v(o):
        return o[..., 0] * 10 + o[..., 2]

    values, next_values = batch_values(value, batch, chunk=7)
    np.testing.assert_allclose(values, v(batch.obs), rtol=1e-6)
    want = np.concatenate([v(batch.obs[1:]), v(batch.next_obs)[None]])
    t, n = batch.final_index.T
    want[t, n] = v(batch.final_obs)
    np.testing.assert_allclose(next_values, want, rtol=1e-6)
    assert not np.allclose(next_values[t, n], v(batch.obs[np.minimum(t + 1, 59), n]))


def test_rollout_refuses_next_step_autoreset():
    venv = gym.make_vec("CartPole-v1", num_envs=2, vectorization_mode="sync")
    policy = Policy(FlatEncoder(4), discrete=True, act_dim=2)
    with pytest.raises(ValueError, match="autoreset_mode"):
        start_rollout(venv, 0)
    venv.close()
    venv = make_sync_vec("CartPole-v1", 2)
    state = start_rollout(venv, 0)
    with pytest.raises(ValueError, match="n_steps"):
        collect_rollout(policy, venv, 0, state=state, generator=torch.Generator())
    venv.close()


def test_transition_next_obs_is_the_true_next_state(maze_batches):
    from visgail.learn.rollout import transition_next_obs

    _, first, second, _ = maze_batches
    for batch, after in ((first, second.obs[0]), (second, None)):
        nxt = transition_next_obs(batch)
        assert nxt.shape == batch.obs.shape
        t, n = batch.final_index.T
        np.testing.assert_array_equal(nxt[t, n], batch.final_obs)  # not the next episode's first frame
        assert not np.array_equal(nxt[t, n], np.concatenate([batch.obs[1:], batch.next_obs[None]])[t, n])
        cont = ~batch.dones
        cont[-1] = False
        np.testing.assert_array_equal(nxt[:-1][cont[:-1]], batch.obs[1:][cont[:-1]])
        last = ~batch.dones[-1]
        np.testing.assert_array_equal(nxt[-1][last], batch.next_obs[last])
        if after is not None:
            np.testing.assert_array_equal(batch.next_obs, after)


def test_rollout_can_prepare_each_frame_as_it_arrives():
    """``prepare``: the batch holds the prepared frames (obs, next_obs and final_obs, the
    same as preparing the raw batch afterwards), the policy reads them, and the returned
    state holds the env's own frames, so the next collection goes on as without it."""
    import functools

    from visgail.learn.keypoints import CellKeypointEncoder
    from visgail.learn.nets import prepare_observations

    torch.manual_seed(0)
    policy = Policy(CellKeypointEncoder(matmul=True), discrete=False, log_std_init=0.5)
    prepare = functools.partial(prepare_observations, policy.encoder)
    runs = []
    for fn in (None, prepare):
        venv = _maze()
        state = start_rollout(venv, 3)
        gen = torch.Generator().manual_seed(3)
        batch, state = collect_rollout(policy, venv, 16, state=state, generator=gen, prepare=fn)
        runs.append((batch, state))
        venv.close()
    (raw, raw_state), (done, done_state) = runs
    assert len(raw.final_obs) > 0  # episodes ended inside the collection
    assert done.obs.shape == (16, 4, 3, 10, 10) and done.obs.dtype == np.float32
    # the pooling's products round by batch size (here 4 frames a step, 1-3 finished
    # episodes, against all 64 at once): equal up to float32 rounding
    close = functools.partial(np.testing.assert_allclose, rtol=0, atol=1e-6)
    close(done.obs.reshape(64, 3, 10, 10), prepare(raw.obs.reshape(64, 53, 53, 3)))
    close(done.next_obs, prepare(raw.next_obs))
    close(done.final_obs, prepare(raw.final_obs))
    np.testing.assert_allclose(done.log_probs, raw.log_probs, atol=1e-5)
    np.testing.assert_array_equal(done_state.obs, raw_state.obs)
    assert done_state.obs.dtype == np.uint8


def test_batch_values_read_the_observations_in_the_form_given(maze_batches):
    policy, batch, _, _ = maze_batches
    from visgail.learn.nets import ValueNet

    torch.manual_seed(0)
    value = ValueNet(ImageEncoder())
    flat = torch.as_tensor(batch.obs.reshape(-1, 53, 53, 3))
    for a, b in zip(batch_values(value, batch), batch_values(value, batch, obs=flat, chunk=7), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="obs holds 63 observations, the batch 64"):
        batch_values(value, batch, obs=flat[:63])
