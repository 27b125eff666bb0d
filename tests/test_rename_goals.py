"""Game 2's goal renaming (``visgail.learn.augment.rename_goals``), Games 3 and 9's cue
swap (``swap_cues``) and notebook 08's weight averaging (``MissionBCConfig.ema_decay``)."""

from dataclasses import replace

import numpy as np
import pytest
import torch

from visgail.env.constants import Obj
from visgail.env.datasets import DatasetMeta, ExpertDataset
from visgail.env.games import get_game
from visgail.env.world import World
from visgail.learn.augment import CUE_SWAPS, rename_goals, rename_mission, swap_cue_mission, swap_cues
from visgail.learn.mission_bc import MissionBCConfig, train_bc
from visgail.learn.mission_policy import MissionPolicy, MissionPolicyConfig
from visgail.studies.all_games import AllGamesBudget
from visgail.studies.all_games_data import HELDOUT, demonstrations

SMALL = MissionPolicyConfig(keypoints=4, anchors=2, cell_hidden=8, embed=8, mission_hidden=16, mix_hidden=32, memory=4)


def _frames_dataset(images: np.ndarray, missions: list[str], game: int = 2) -> ExpertDataset:
    n = len(images)
    meta = DatasetMeta(game=game, obs_type="image", action_type="discrete", n_trajectories=n, seed=0,
                       noise_std=0.0, goal_pos=None, spawn_radius=None, max_steps=300)  # fmt: skip
    return ExpertDataset(observations=images, actions=np.zeros(n, np.int64), positions=np.zeros((n, 2), np.float32),
                         episode_starts=np.arange(n + 1), successes=np.ones(n, bool), missions=tuple(missions),
                         meta=meta)  # fmt: skip


def test_renamed_frames_are_the_renamed_layouts_frames_pixel_for_pixel():
    w = World(get_game(2), 4, continuous=False)
    w.rngs = [np.random.default_rng(i) for i in range(4)]
    w.reset_worlds(np.arange(4))
    w.agent[0] = next((x, y) for o, x, y in w.layouts[0].objects if o.name == "GOAL1")  # the agent over a goal
    renames = [(1, 2, 0), (2, 0, 1), (0, 2, 1), (0, 1, 2)]
    out = rename_goals(_frames_dataset(w.images(), list(w.missions)), renames)
    want = World(get_game(2), 4, continuous=False)
    want.static, want.agent = w.static.copy(), w.agent.copy()
    for i, r in enumerate(renames):  # goal k's channel (1 + k) becomes goal r[k]'s
        for k in range(3):
            want.static[i, :, :, 1 + r[k]] = w.static[i, :, :, 1 + k]
    np.testing.assert_array_equal(out.observations, want.images())
    assert not np.array_equal(out.observations[0], w.images()[0])
    assert out.missions[3] == w.missions[3] and out.missions[0] == rename_mission(w.missions[0], renames[0])


@pytest.mark.parametrize("game", [3, 9])
def test_swapped_cue_frames_are_the_swapped_layouts_and_keep_the_target(game):
    n = 6
    w = World(get_game(game), n, continuous=False)
    w.rngs = [np.random.default_rng(i) for i in range(n)]
    w.reset_worlds(np.arange(n))
    out = swap_cues(_frames_dataset(w.images(), list(w.missions), game=game))
    want = World(get_game(game), n, continuous=False)
    want.static, want.agent = w.static.copy(), w.agent.copy()
    ch = get_game(game).objects.index
    for a, b in CUE_SWAPS[game]:
        want.static[..., [ch(a), ch(b)]] = w.static[..., [ch(b), ch(a)]]
    np.testing.assert_array_equal(out.observations, want.images())
    assert all(not np.array_equal(o, f) for o, f in zip(out.observations, w.images()))
    for i, mission in enumerate(out.missions):  # the game's rule, read off the swapped layout, gives the same cells
        s = want.static[i]
        if game == 3:
            assert mission == w.missions[i]
            target = s[..., ch(Obj.GOAL0)] if s[..., ch(Obj.INDICATOR_RED)].any() else s[..., ch(Obj.GOAL1)]
        else:
            assert mission != w.missions[i] and mission.split()[3] in ("Water", "Grass")
            target = s[..., ch(Obj.WATER if "Water" in mission else Obj.GRASS)]
        np.testing.assert_array_equal(target.astype(bool), w.region[i])


def test_swap_cues_names_bad_input():
    assert swap_cue_mission(9, "Go to a Water tile") == "Go to a Grass tile"
    ds = _frames_dataset(np.zeros((2, 53, 53, 3), np.uint8), ["Go to Goal0"] * 2, game=1)
    with pytest.raises(ValueError, match=r"swap_cues takes only games \[3, 9\]"):
        swap_cues(ds)
    with pytest.raises(ValueError, match="obs_type"):
        swap_cues(replace(ds, meta=replace(ds.meta, game=9, obs_type="manyhot")))
    with pytest.raises(ValueError, match="swap_cues must be a tuple of action types"):
        AllGamesBudget(swap_cues="continuous")


def test_renamed_missions_name_the_renamed_goals():
    assert rename_mission("Go to Goal1, then Goal0, then Goal2", (2, 0, 1)) == "Go to Goal0, then Goal2, then Goal1"
    assert rename_mission("Go to Goal1, then Goal0, then Goal2", (0, 1, 2)) == "Go to Goal1, then Goal0, then Goal2"


def test_rename_goals_names_bad_input():
    ds = _frames_dataset(np.zeros((2, 53, 53, 3), np.uint8), ["Go to Goal0"] * 2)
    with pytest.raises(ValueError, match="renames must be 2 permutations"):
        rename_goals(ds, [(0, 1, 2)])
    with pytest.raises(ValueError, match="renames must be 2 permutations"):
        rename_goals(ds, [(0, 1, 1), (0, 1, 2)])
    with pytest.raises(ValueError, match=r"rename only \[2\]"):
        rename_goals(_frames_dataset(ds.observations, ["Go to Goal0"] * 2, game=1), [(0, 1, 2)] * 2)
    with pytest.raises(ValueError, match="obs_type"):
        rename_goals(replace(ds, meta=replace(ds.meta, obs_type="manyhot")), [(0, 1, 2)] * 2)


def test_renamed_demonstrations_show_every_trained_order_and_one_per_epoch():
    policy = MissionPolicy(SMALL, discrete=True)
    kw = dict(action_type="discrete", seed=0, policy=policy, mirror=True, transpose=True)
    plain, renamed = demonstrations(2, 20, **kw), demonstrations(2, 20, rename=True, **kw)
    assert plain.groups is None and len(plain) == 160 and len(renamed) == 5 * 160
    held = {"Go to Goal{}, then Goal{}, then Goal{}".format(*o) for o in HELDOUT[2]}
    assert not held & set(renamed.missions)
    for e in (0, 37, 159):  # each demonstration image under 5 renamings, its own mission among them
        members = np.nonzero(renamed.groups == renamed.groups[e])[0]
        assert len(members) == 5 and len({renamed.missions[m] for m in members}) == 5
        assert plain.missions[e] in {renamed.missions[m] for m in members}
        rows = [renamed.actions[renamed.starts[m] : renamed.starts[m + 1]] for m in members]
        assert all(torch.equal(r, plain.actions[plain.starts[e] : plain.starts[e + 1]]) for r in rows)
    rng = np.random.default_rng(0)
    draws = [renamed.draw(rng) for _ in range(20)]
    assert all(len(d) == 160 and sorted(renamed.groups[d]) == sorted(set(renamed.groups)) for d in draws)
    assert len({int(d[3]) for d in draws}) == 5  # over epochs, every renaming of a demonstration is shown
    # DAgger's episodes join as groups of their own; elsewhere renaming does nothing
    both = type(renamed).concat([renamed, plain])
    assert len(set(both.groups)) == 160 + 160 and len(both.draw(rng)) == 320
    assert demonstrations(8, 5, rename=True, **kw).missions == demonstrations(8, 5, **kw).missions
    every = demonstrations(2, 20, rename=True, every_renaming=True, **kw)  # every renaming, every epoch
    assert every.groups is None and every.missions == renamed.missions and len(every.draw(rng)) == 5 * 160


def test_every_renaming_needs_the_renaming():
    with pytest.raises(ValueError, match="every_renaming=True needs rename_goals=True"):
        AllGamesBudget(every_renaming=True)
    with pytest.raises(ValueError, match="every_renaming=True needs rename=True"):
        demonstrations(
            2, 2, action_type="discrete", seed=0, policy=MissionPolicy(SMALL, discrete=True), every_renaming=True
        )


def test_train_bc_ends_at_the_moving_average_of_its_steps():
    policy = MissionPolicy(SMALL, discrete=True)
    torch.manual_seed(0)
    data = demonstrations(1, 6, action_type="discrete", seed=0, policy=policy)
    config = MissionBCConfig(batch_episodes=2, tbptt=4, ema_decay=0.8)
    opt = torch.optim.Adam(policy.parameters(), lr=1e-2)
    avg, seen = None, []

    def record(*_):
        nonlocal avg
        w = {k: v.detach().clone() for k, v in policy.state_dict().items()}
        avg = w if avg is None else {k: 0.8 * avg[k] + 0.2 * w[k] for k in w}
        seen.append(w)

    opt.register_step_post_hook(record)
    history = []
    train_bc(policy, data, config, epochs=2, opt=opt, rng=np.random.default_rng(0), history=history, phase="bc")
    assert len(seen) > 10 and len(history) == 2
    for k, v in policy.state_dict().items():
        torch.testing.assert_close(v, avg[k], rtol=1e-5, atol=1e-6)
    assert not torch.equal(policy.state_dict()["head.0.weight"], seen[-1]["head.0.weight"])
    with pytest.raises(ValueError, match="ema_decay"):
        MissionBCConfig(ema_decay=1.0)
