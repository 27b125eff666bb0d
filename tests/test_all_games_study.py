"""Issue 10's study: held-out missions, demonstrations, the run's shape, bad input, and a
behavioural check that BC on the mission policy beats a random policy."""

import numpy as np
import pytest
import torch
from gymnasium.utils import seeding

from visgail.env.constants import ACTION_TYPES
from visgail.env.games import get_game
from visgail.learn.augment import CUE_SWAPS, RENAMEABLE_GAMES, mirror_mission
from visgail.learn.checkpoint import CheckpointError, save_checkpoint
from visgail.learn.evaluate import evaluate, random_policy
from visgail.learn.mission_bc import Episodes, MissionBCConfig, train_bc
from visgail.learn.mission_policy import MissionPolicy, MissionPolicyConfig
from visgail.studies.all_games import BUDGETS, AllGamesBudget, evaluate_games, load_mission_policy, run_all_games
from visgail.studies.all_games_data import HELDOUT, demonstrations, layout_seeds, mission_key


def test_heldout_sets_are_a_fifth_or_more_and_closed_under_the_flips_and_the_transpose():
    assert len(HELDOUT[8]) >= 20 and len(HELDOUT[6]) >= 0.2 * 36 and len(HELDOUT[2]) == 1
    assert all((9 - x, y) in HELDOUT[8] and (x, 9 - y) in HELDOUT[8] for x, y in HELDOUT[8])
    assert all((-dx, dy) in HELDOUT[6] and (dx, -dy) in HELDOUT[6] for dx, dy in HELDOUT[6])
    assert all((y, x) in HELDOUT[8] for x, y in HELDOUT[8]) and all((b, a) in HELDOUT[6] for a, b in HELDOUT[6])
    assert all(sum(c[axis] == v for c in HELDOUT[8]) == 2 for axis in (0, 1) for v in range(10))
    # Game 2's missions name goals only, which the flips leave as they are
    assert all(mirror_mission(2, "Go to Goal2, then Goal0, then Goal1", flip_x=fx, flip_y=1) ==
               "Go to Goal2, then Goal0, then Goal1" for fx in (0, 1))  # fmt: skip


def test_layout_seeds_pick_held_out_layouts_and_demonstrations_avoid_them():
    g = get_game(8)
    seeds = layout_seeds(8, 30, start=123, heldout=True)
    assert len(seeds) == 30 and all(mission_key(8, g.sample(seeding.np_random(s)[0])) in HELDOUT[8] for s in seeds)
    policy = MissionPolicy(discrete=True)
    demos = demonstrations(8, 20, action_type="discrete", seed=0, policy=policy, mirror=True, transpose=True)
    assert len(demos) == 160
    cells = {tuple(int(c) for c in m.removeprefix("Go to ").split(",")) for m in demos.missions}
    assert not cells & HELDOUT[8]
    with pytest.raises(ValueError, match="transpose"):
        demonstrations(8, 20, action_type="discrete", seed=0, policy=policy, transpose=True)


def test_bad_input_is_named_before_any_work():
    with pytest.raises(ValueError, match="variant"):
        run_all_games("lstm", 0)
    with pytest.raises(ValueError, match="action_type"):
        run_all_games("film", 0, action_type="diagonal")
    with pytest.raises(ValueError, match="budget"):
        run_all_games("film", 0, budget="huge")
    with pytest.raises(ValueError, match="games"):
        run_all_games("film", 0, games=(12,))
    with pytest.raises(ValueError, match="transpose=True needs mirror=True"):
        AllGamesBudget(mirror=False, transpose=True)
    for dart in ("continuous", ("diagonal",)):
        with pytest.raises(ValueError, match=r"dart must be a tuple of action types from \['continuous', 'discrete'\]"):
            AllGamesBudget(dart=dart)
    for noise in (0.0, -0.3, float("nan")):
        with pytest.raises(ValueError, match="dart_noise_std must be a finite number > 0"):
            AllGamesBudget(dart_noise_std=noise)
    for games in (3, "34", (3, 12)):
        with pytest.raises(ValueError, match=r"dart_games must be a tuple of games from \[1, 2, "):
            AllGamesBudget(dart_games=games)
    policy = MissionPolicy(discrete=True)
    sizes = [len(demonstrations(1, 3, action_type="discrete", seed=0, policy=policy, mirror=m, transpose=t))
             for m, t in ((False, False), (True, False), (True, True))]  # fmt: skip
    assert sizes == [3, 12, 24]


def test_no_game_is_both_renamed_and_cue_swapped():
    """``demonstrations`` returns a game's cue-swapped episodes before any renaming: the
    two augmentations are written for disjoint games, and a game in both would lose one."""
    assert not set(RENAMEABLE_GAMES) & set(CUE_SWAPS)


def test_dart_is_per_action_type_and_per_game():
    everywhere = AllGamesBudget(dart=("discrete",))
    plain = dict(dart_noise_std=0.3, dart_keep_shortening=False)
    assert [everywhere.dart_kwargs(g, "discrete") for g in (1, 2, 11)] == [plain] * 3
    assert everywhere.dart_kwargs(2, "continuous") == {}
    some = AllGamesBudget(dart=ACTION_TYPES, dart_noise_std=0.2, dart_games=(3, 4), dart_keep_shortening=True)
    noise = [some.dart_kwargs(g, a).get("dart_noise_std") for g in (2, 3, 4) for a in ACTION_TYPES]
    assert noise == [None, None, 0.2, 0.2, 0.2, 0.2]
    # kept labels are for discrete moves; continuous DART keeps its noise-free ones
    assert [some.dart_kwargs(3, a)["dart_keep_shortening"] for a in ("continuous", "discrete")] == [False, True]
    assert BUDGETS["full"].dart_kwargs(2, "continuous") == plain and BUDGETS["full"].dart_kwargs(2, "discrete") == {}


def test_kept_dart_labels_reach_the_demonstrations(tmp_path):
    policy = MissionPolicy(discrete=True)
    kw = dict(action_type="discrete", seed=0, policy=policy, data_dir=str(tmp_path), dart_noise_std=0.3)
    clean, kept = (demonstrations(4, 3, dart_keep_shortening=k, **kw) for k in (False, True))
    assert torch.equal(clean.cells, kept.cells) and not torch.equal(clean.actions, kept.actions)
    assert len(list(tmp_path.glob("*keep_shortening-True*"))) == 1
    with pytest.raises(ValueError, match="keep_shortening=True needs clean_labels=True"):
        demonstrations(4, 3, dart_keep_shortening=True, **(kw | dict(dart_noise_std=None)))


def test_dart_demonstrations_share_the_states_and_relabel_the_moves(tmp_path):
    policy = MissionPolicy(discrete=False)
    kw = dict(action_type="continuous", seed=0, policy=policy, data_dir=str(tmp_path))
    plain = demonstrations(4, 3, **kw)
    dart = demonstrations(4, 3, dart_noise_std=0.3, **kw)
    again = demonstrations(4, 3, dart_noise_std=0.3, **kw)  # from the cache
    assert np.array_equal(dart.actions, again.actions)
    assert len(plain) == len(dart) == 3 and plain.missions == dart.missions
    # noisier rollouts, noise-free labels: unit headings (or the exact last step), not the
    # noisy expert's moves, which are clipped to the box but rarely of length 1
    norms, plain_norms = (np.linalg.norm(d.actions.numpy(), axis=1) for d in (dart, plain))
    assert ((np.abs(norms - 1) < 1e-5) | (norms < 1)).all()
    assert np.mean(np.abs(norms - 1) < 1e-5) > 0.8 > np.mean(np.abs(plain_norms - 1) < 1e-5)


def test_swapped_demonstrations_double_games_3_and_9_with_the_cue_exchanged(tmp_path):
    policy = MissionPolicy(discrete=True)
    kw = dict(action_type="discrete", seed=0, policy=policy, data_dir=str(tmp_path))
    for game in (3, 9):
        plain, swapped = demonstrations(game, 4, **kw), demonstrations(game, 4, swap=True, **kw)
        assert len(swapped) == 8 and swapped.groups is None
        assert np.array_equal(swapped.actions, torch.cat([plain.actions, plain.actions]))
        assert not torch.equal(swapped.cells[: len(plain.cells)], swapped.cells[len(plain.cells) :])
        words = [m.split()[3] for m in swapped.missions]
        assert swapped.missions[:4] == plain.missions and (game == 3) == (swapped.missions[4:] == plain.missions)
        assert game == 3 or all({a, b} == {"Water", "Grass"} for a, b in zip(words[:4], words[4:]))
    plain, swapped = demonstrations(7, 2, **kw), demonstrations(7, 2, swap=True, **kw)  # no cue: unchanged
    assert swapped.missions == plain.missions and torch.equal(swapped.cells, plain.cells)


def test_quick_continuous_run_has_the_documented_shape_and_loadable_weights(tmp_path):
    out = run_all_games("film", 0, action_type="continuous", budget="quick", games=(1, 8), data_dir=str(tmp_path),
                        save_dir=str(tmp_path / "w"))  # fmt: skip
    assert set(out["bc"]) == {"1", "8"} == set(out["dagger"]) and set(out["heldout"]) == {"8"}
    assert out["expert_queries"] > 0 and out["action_type"] == "continuous"
    for e in out["bc"].values():
        assert e["ratio"] == pytest.approx(e["mean"] / e["expert"]["mean"]) and 0 <= e["success_rate"] <= 1
    policy = load_mission_policy(tmp_path / "w" / "dagger.pt")
    assert not policy.discrete
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError):
        load_mission_policy(tmp_path / "bad.pt")


def test_bc_on_the_mission_policy_beats_a_random_policy(tmp_path):
    torch.manual_seed(0)
    policy = MissionPolicy(discrete=True)
    data = Episodes.concat([demonstrations(7, 30, action_type="discrete", seed=0, policy=policy, mirror=True,
                                           data_dir=str(tmp_path))])  # fmt: skip
    config = MissionBCConfig(epochs=8)
    opt = torch.optim.Adam(policy.parameters(), lr=config.lr)
    history = []
    train_bc(policy, data, config, epochs=8, opt=opt, rng=np.random.default_rng(0), history=history, phase="bc")
    assert history[-1]["train_loss"] < 0.7 * history[0]["train_loss"]
    learned = evaluate_games(policy, [7], 50, seed=0, action_type="discrete", max_steps=60)["7"]
    rand = evaluate(random_policy("discrete", seed=0), 7, 50, obs_type="image", action_type="discrete", max_steps=60)
    assert learned["success_rate"] > rand.success_rate + 0.3 and learned["mean"] < rand.mean


def test_weights_saved_before_a_field_existed_load_as_they_were_trained(tmp_path):
    policy = MissionPolicy(MissionPolicyConfig(nearest_gain=1.0, frame_context=False, memory=4), discrete=True)
    state = {"state_dict": policy.state_dict(), "discrete": True}
    save_checkpoint(tmp_path / "new.pt", kind="mission_policy", state=state, config=policy.config)
    assert load_mission_policy(tmp_path / "new.pt").config == policy.config
    old = tmp_path / "old.pt"  # the same file as written before the fields: no such keys
    save_checkpoint(old, kind="mission_policy", state=state, config=policy.config)
    payload = torch.load(old, weights_only=True)
    del payload["config"]["nearest_gain"], payload["config"]["frame_context"]
    torch.save(payload, old)
    assert MissionPolicyConfig().nearest_gain != 1.0 and MissionPolicyConfig().frame_context
    loaded = load_mission_policy(old)
    assert loaded.config == policy.config
    images = torch.zeros(1, 53, 53, 3, dtype=torch.uint8)
    with torch.no_grad():
        want = policy(images, ["Go to Goal0"], None)[0].logits
        assert torch.equal(loaded(images, ["Go to Goal0"], None)[0].logits, want)


@pytest.mark.parametrize("value", [False, True])
def test_weights_saved_with_a_field_removed_since_load_only_at_its_kept_value(tmp_path, value):
    policy = MissionPolicy(MissionPolicyConfig(memory=4), discrete=True)
    path = tmp_path / "trace.pt"
    save_checkpoint(path, kind="mission_policy", state={"state_dict": policy.state_dict(), "discrete": True},
                    config=policy.config)  # fmt: skip
    payload = torch.load(path, weights_only=True)
    payload["config"]["visited_trace"] = value  # as written when the field existed
    torch.save(payload, path)
    if value:
        with pytest.raises(ValueError, match="visited_trace=True.*removed"):
            load_mission_policy(path)
    else:
        assert load_mission_policy(path).config == policy.config
