"""Expert datasets: deterministic, saved and loaded intact, bad files refused."""

import numpy as np
import pytest

from visgail.env.datasets import DatasetError, expert_dataset, generate_dataset, load_dataset, save_dataset


@pytest.fixture(scope="module")
def small():
    return generate_dataset(2, 20, obs_type="image", action_type="discrete", seed=3)


def test_shapes_and_offsets(small):
    assert small.n_trajectories == 20
    assert small.observations.shape[1:] == (53, 53, 3) and small.observations.dtype == np.uint8
    assert small.actions.shape == (len(small.observations),) and small.actions.dtype == np.int64
    assert small.episode_starts[0] == 0 and small.episode_starts[-1] == len(small.observations)
    assert small.successes.mean() >= 0.95
    assert all(m.startswith("Go to Goal") for m in small.missions)
    obs, act = small.trajectory(4)
    assert len(obs) == len(act) == small.lengths[4]


def test_same_seed_same_data_other_seed_other_data(small):
    again = generate_dataset(2, 20, obs_type="image", action_type="discrete", seed=3)
    other = generate_dataset(2, 20, obs_type="image", action_type="discrete", seed=4)
    assert np.array_equal(again.observations, small.observations)
    assert np.array_equal(again.actions, small.actions)
    assert not np.array_equal(other.episode_starts, small.episode_starts) or not np.array_equal(
        other.observations, small.observations
    )


def test_trajectories_replay_in_the_env(small):
    """Each stored trajectory starts from the layout of world i seeded with seed + i."""
    import gymnasium as gym

    import visgail

    env = gym.make(visgail.GAMES[2], obs_type="image", action_type="discrete")
    for i in (0, 7, 19):
        obs, _ = env.reset(seed=3 + i)
        traj_obs, traj_act = small.trajectory(i)
        for t, a in enumerate(traj_act):
            assert np.array_equal(obs, traj_obs[t])
            obs, _, term, trunc, _ = env.step(int(a))
        assert term == small.successes[i]


def test_continuous_manyhot_section_4_2(tmp_path):
    ds = generate_dataset(1, 50, obs_type="manyhot", action_type="continuous", seed=0, goal_pos=(5, 5), spawn_radius=3)
    assert ds.observations.shape[1:] == (10, 10, 3)
    assert ds.actions.shape[1:] == (2,) and np.abs(ds.actions).max() <= 1
    assert (ds.observations[:, 5, 5, 1] == 1).all()
    assert ds.meta.goal_pos == (5, 5) and ds.meta.spawn_radius == 3.0


def test_round_trip(small, tmp_path):
    path = save_dataset(small, tmp_path / "d.npz")
    back = load_dataset(path, expect={"game": 2, "seed": 3, "obs_type": "image"})
    assert back.meta == small.meta
    assert back.missions == small.missions
    for field in ("observations", "actions", "episode_starts", "successes"):
        assert np.array_equal(getattr(back, field), getattr(small, field))
    assert not list(tmp_path.glob("*.tmp"))


def test_bad_files_are_refused(small, tmp_path):
    path = save_dataset(small, tmp_path / "d.npz")
    with pytest.raises(DatasetError, match="no expert dataset"):
        load_dataset(tmp_path / "missing.npz")
    with pytest.raises(DatasetError, match="seed=3, expected 5"):
        load_dataset(path, expect={"seed": 5})
    with pytest.raises(ValueError, match="unknown dataset field"):
        load_dataset(path, expect={"colour": 5})
    truncated = tmp_path / "t.npz"
    truncated.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(DatasetError, match="truncated or corrupt"):
        load_dataset(truncated)
    foreign = tmp_path / "f.npz"
    np.savez(foreign, x=np.zeros(3))
    with pytest.raises(DatasetError, match="not a visgail expert dataset"):
        load_dataset(foreign)


def test_cache_generates_once_and_reloads(tmp_path):
    a = expert_dataset(1, 10, obs_type="manyhot", action_type="discrete", seed=1, directory=tmp_path, progress=False)
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1
    b = expert_dataset(1, 10, obs_type="manyhot", action_type="discrete", seed=1, directory=tmp_path, progress=False)
    assert np.array_equal(a.observations, b.observations)
    files[0].write_bytes(b"garbage")  # a damaged cache is rebuilt from the seed
    c = expert_dataset(1, 10, obs_type="manyhot", action_type="discrete", seed=1, directory=tmp_path, progress=False)
    assert np.array_equal(a.actions, c.actions)


def test_bad_arguments():
    with pytest.raises(ValueError, match="n_trajectories"):
        generate_dataset(1, 0, obs_type="image", action_type="discrete", seed=0)
    with pytest.raises(ValueError, match="unknown game"):
        generate_dataset(13, 5, obs_type="image", action_type="discrete", seed=0)


def test_positions_match_the_manyhot_agent_channel():
    from visgail.studies.action_field import visited_cells

    ds = generate_dataset(1, 30, obs_type="manyhot", action_type="discrete", seed=2)
    counts = visited_cells(ds)
    assert np.array_equal(counts, ds.observations[..., 0].astype(int).sum(0))
    assert counts.sum() == len(ds.observations)


def test_summary_counts_the_rows_and_the_successes(small):
    s = small.summary()
    assert s["n_trajectories"] == len(small.episode_starts) - 1
    assert s["n_states"] == small.episode_starts[-1] == len(small.actions)
    assert s["mean_length"] == pytest.approx(s["n_states"] / s["n_trajectories"])
    assert s["success_rate"] == pytest.approx(np.mean(small.successes))
    assert 0.0 <= s["success_rate"] <= 1.0


def test_clean_labels_keep_the_noisy_rollout_and_label_it_with_the_noise_free_moves(tmp_path):
    """DART (``clean_labels``): the same states as the noisy rollout, each labelled with the
    expert's noise-free move there; the flag travels with the file and names the cache."""
    from visgail.env.constants import MAX_STEPS
    from visgail.env.expert import heading_actions

    kw = dict(obs_type="manyhot", action_type="continuous", seed=4, noise_std=0.3)
    noisy = generate_dataset(3, 12, **kw)
    clean = generate_dataset(3, 12, clean_labels=True, **kw)
    assert clean.meta.clean_labels and not noisy.meta.clean_labels
    for field in ("observations", "positions", "episode_starts", "successes"):
        assert np.array_equal(getattr(clean, field), getattr(noisy, field))
    assert np.abs(clean.actions - noisy.actions).max() > 0.1
    # relabel by hand: replay the noisy moves and ask the noise-free expert at each state
    import gymnasium as gym

    import visgail
    from visgail.env.expert import find_world

    env = gym.make(visgail.GAMES[3], obs_type="manyhot", action_type="continuous", max_steps=MAX_STEPS)
    for i in (0, 5, 11):
        env.reset(seed=4 + i)
        _, moves = noisy.trajectory(i)
        labels = []
        for a in moves:
            labels.append(heading_actions(find_world(env))[0])
            env.step(a)
        assert np.allclose(np.array(labels), clean.trajectory(i)[1])
    path = save_dataset(clean, tmp_path / "c.npz")
    assert load_dataset(path, expect={"clean_labels": True}).meta == clean.meta
    with pytest.raises(DatasetError, match="clean_labels=True, expected False"):
        load_dataset(path, expect={"clean_labels": False})


def test_kept_shortening_moves_label_the_move_taken_and_relabel_only_the_others():
    """DART with ``keep_shortening`` (discrete): the same rollout; at every state the label
    brings the agent one cell nearer its target, and it is the move the noisy expert took
    wherever that one did (checked by replaying the moves)."""
    import gymnasium as gym

    import visgail
    from visgail.env.expert import find_world, heading_actions, shortening_moves

    kw = dict(obs_type="manyhot", action_type="discrete", seed=2, noise_std=0.3)
    noisy = generate_dataset(2, 30, **kw)
    clean = generate_dataset(2, 30, clean_labels=True, **kw)
    kept = generate_dataset(2, 30, clean_labels=True, keep_shortening=True, **kw)
    assert kept.meta.keep_shortening and not clean.meta.keep_shortening
    assert np.array_equal(kept.observations, noisy.observations)
    taken, relabelled = np.mean(kept.actions == noisy.actions), np.mean(clean.actions == noisy.actions)
    assert 0.95 < taken < 1.0 and relabelled < 0.9  # a few off-path moves relabelled; clean: a fifth or more
    env = gym.make(visgail.GAMES[2], obs_type="manyhot", action_type="discrete")
    for i in range(30):
        env.reset(seed=2 + i)
        _, moves = noisy.trajectory(i)
        for a, label in zip(moves, kept.trajectory(i)[1]):
            world = find_world(env)
            assert shortening_moves(world, np.array([label]))[0]
            ok = shortening_moves(world, np.array([a]))[0]
            assert label == (a if ok else heading_actions(world)[0])
            env.step(int(a))
    for bad in (dict(clean_labels=False), dict(clean_labels=True, action_type="continuous")):
        with pytest.raises(ValueError, match="keep_shortening=True needs clean_labels=True and action_type='discrete'"):
            generate_dataset(2, 2, **(kw | dict(keep_shortening=True) | bad))
    with pytest.raises(ValueError, match="shortening_moves takes discrete moves"):
        env_c = gym.make(visgail.GAMES[2], obs_type="manyhot", action_type="continuous")
        env_c.reset(seed=0)
        shortening_moves(find_world(env_c), np.array([0]))


def test_files_written_before_clean_labels_read_as_the_noisy_moves(small, tmp_path):
    import json

    path = save_dataset(small, tmp_path / "old.npz")
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(str(arrays["header"]))
    del header["meta"]["clean_labels"], header["meta"]["keep_shortening"]
    arrays["header"] = np.array(json.dumps(header))
    np.savez_compressed(path, **arrays)
    assert load_dataset(path, expect={"clean_labels": False}).meta == small.meta


def test_the_cache_keeps_clean_and_noisy_labels_apart(tmp_path):
    kw = dict(obs_type="manyhot", action_type="continuous", seed=1, directory=tmp_path, progress=False)
    plain = expert_dataset(1, 4, **kw)
    dart = expert_dataset(1, 4, noise_std=0.3, clean_labels=True, **kw)
    names = sorted(p.name for p in tmp_path.glob("*.npz"))
    assert names == ["game1_n4_action_type-continuous_clean_labels-True_noise_std-0.3_obs_type-manyhot_seed-1.npz",
                     "game1_n4_action_type-continuous_obs_type-manyhot_seed-1.npz"]  # fmt: skip
    assert dart.meta.clean_labels and not plain.meta.clean_labels
