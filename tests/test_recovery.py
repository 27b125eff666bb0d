"""Games 2 and 4's recovery episodes (``visgail.learn.recovery``), their untrained steps
(``Episodes.trained``) and notebook 08's use of them (``AllGamesBudget.recover``)."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from gymnasium.utils import seeding

from visgail.env.constants import ACTION_DELTAS
from visgail.env.datasets import expert_dataset
from visgail.env.games import get_game
from visgail.env.world import World
from visgail.learn.mission_bc import Episodes, episode_loss
from visgail.learn.mission_policy import MissionPolicy, MissionPolicyConfig
from visgail.learn.recovery import backwards, next_corner, recoveries, walk
from visgail.studies.all_games import AllGamesBudget
from visgail.studies.all_games_data import demonstrations

SMALL = MissionPolicyConfig(keypoints=4, anchors=2, cell_hidden=8, embed=8, mission_hidden=16, mix_hidden=32, memory=4)


def _data(n, tmp_path, game=2):
    kw = dict(obs_type="image", action_type="discrete", seed=0, directory=str(tmp_path), progress=False)
    return expert_dataset(game, n, **kw), [get_game(game).sample(seeding.np_random(i)[0]) for i in range(n)]


def _cells(layout):
    (a, b), (ys, xs) = layout.waypoints, np.nonzero(layout.region)
    return tuple(a), tuple(b), (int(xs[0]), int(ys[0]))


def test_walks_and_legs_walked_backwards_are_shortest():
    cells, moves = walk((1, 2), (4, 0), x_first=True)
    assert cells == [(1, 2), (2, 2), (3, 2), (4, 2), (4, 1)] and len(moves) == 5
    back_cells, back = backwards(cells, moves, (4, 0))
    assert back_cells[0] == (4, 0) and len(back) == 5
    here = np.array((4, 0))
    for c, m in zip(back_cells, back):  # each move one cell nearer the leg's start
        assert tuple(here) == c
        here = here + ACTION_DELTAS[m]
    assert tuple(here) == (1, 2)


def test_a_recovery_goes_to_a_goal_out_of_turn_untrained_then_back_trained(tmp_path):
    n = 30
    ds, layouts = _data(n, tmp_path)
    out, trained = recoveries(ds, layouts, np.random.default_rng(0))
    assert out.n_trajectories == n and len(trained) == len(out.actions) and out.missions == ds.missions
    changed = 0
    for i, lay in enumerate(layouts):
        r = slice(out.episode_starts[i], out.episode_starts[i + 1])
        a, b, c = _cells(lay)
        # the episode as the environment plays it: success at the last move and not before
        w = World(get_game(2), 1, continuous=False)
        w.place([0], [lay])
        ends = [bool(w.move(np.asarray([m]))[0]) for m in out.actions[r]]
        assert ends[-1] and not any(ends[:-1])
        t = trained[r]
        if t.all():  # kept as it was
            assert out.lengths[i] == ds.lengths[i]
            np.testing.assert_array_equal(out.actions[r], ds.actions[ds.episode_starts[i] : ds.episode_starts[i + 1]])
            continue
        changed += 1
        cells = [tuple(int(v) for v in p) for p in out.positions[r]]
        resume = next(j for j in range(1, len(cells)) if t[j] and not t[j - 1])  # where training resumes
        untrained = [j for j in range(len(cells)) if not t[j]]
        assert untrained == list(range(untrained[0], resume))  # one untrained walk
        assert cells[resume] in (b, c)  # it ends on a goal out of turn
        assert cells[untrained[0]] in (lay.agent, a)  # from the start ("first") or the first goal ("second")
        np.testing.assert_array_equal(out.observations[r][0], ds.observations[ds.episode_starts[i]])  # same start frame
    assert changed >= n * 2 // 3


def test_recoveries_name_bad_input(tmp_path):
    ds, layouts = _data(3, tmp_path)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match=r"recoveries takes only games \[2, 4\], got game 3"):
        recoveries(replace(ds, meta=replace(ds.meta, game=3)), layouts, rng)
    with pytest.raises(ValueError, match="no DART labels"):
        recoveries(replace(ds, meta=replace(ds.meta, clean_labels=True)), layouts, rng)
    with pytest.raises(ValueError, match="one layout per trajectory: 3, got 1"):
        recoveries(ds, layouts[:1], rng)
    with pytest.raises(ValueError, match=r"recover must be \(\) or \('discrete',\)"):
        AllGamesBudget(recover=("continuous",))
    with pytest.raises(ValueError, match=r"recover_games must be a tuple of games from \[2, 4\], got \(3,\)"):
        AllGamesBudget(recover=("discrete",), recover_games=(3,))
    for bad in (("corners",), (), ("corner", "corner"), "goal0"):
        with pytest.raises(ValueError, match=r"corner_mistakes must be a non-empty tuple of distinct mistakes from "
                           r"\['corner', 'goal0'\], got"):  # fmt: skip
            AllGamesBudget(corner_mistakes=bad)
    with pytest.raises(ValueError, match=r"corner_mistakes must be .* got \('wrong',\)"):
        recoveries(ds, layouts, rng, corner_mistakes=("wrong",))


def test_untrained_steps_step_the_memory_but_carry_no_loss():
    torch.manual_seed(0)
    policy = MissionPolicy(SMALL, discrete=True)
    cells = torch.rand(6, 3, 10, 10)
    acts = torch.tensor([0, 1, 2, 3, 0, 1])
    mission = ["Go to Goal0, then Goal1, then Goal2"]
    base = dict(cells=cells, actions=acts, starts=np.array([0, 6]), missions=mission, games=np.array([2]))
    full, part = Episodes(**base), Episodes(**base, trained=torch.tensor([False, False, True, True, True, True]))
    other = Episodes(**{**base, "actions": torch.tensor([3, 3, 2, 3, 0, 1])},
                     trained=torch.tensor([False, False, True, True, True, True]))  # fmt: skip
    lf, nf = episode_loss(policy, full.batch(np.array([0])), 32)
    lp, np_ = episode_loss(policy, part.batch(np.array([0])), 32)
    lo, _ = episode_loss(policy, other.batch(np.array([0])), 32)
    assert nf == 6 and np_ == 4 and lp < lf and lo == pytest.approx(lp)  # the untrained labels do not count
    both = Episodes.concat([full, part])
    assert both.trained.tolist() == [True] * 6 + part.trained.tolist()


def test_recovery_versions_join_each_demonstrations_group(tmp_path):
    policy = MissionPolicy(SMALL, discrete=True)
    kw = dict(action_type="discrete", seed=0, policy=policy, mirror=True, transpose=True, data_dir=str(tmp_path))
    plain, rec = demonstrations(2, 6, **kw), demonstrations(2, 6, recover=True, **kw)
    assert len(rec) == 2 * len(plain) and plain.trained is None
    np.testing.assert_array_equal(rec.groups, np.tile(np.arange(len(plain)), 2))
    assert rec.trained[: len(plain.actions)].all() and not rec.trained.all()
    assert demonstrations(3, 4, recover=True, **kw).groups is None  # another game: ignored
    assert AllGamesBudget(recover=("discrete",)).recover == ("discrete",)


def test_the_next_corner_is_the_far_corners_neighbour_nearer_goal0s_far_side():
    assert next_corner((9, 9), (4, 3)) == (0, 9)  # (0, 9) 10 moves from (4, 3), (9, 0) 8
    assert next_corner((9, 9), (3, 4)) == (9, 0)
    assert next_corner((0, 0), (6, 5)) == (0, 9)
    assert next_corner((9, 9), (4, 4)) == (9, 0)  # a tie (9 and 9): the first in CORNERS' order


def _game4_versions(out, ds, layouts):
    """Per Game 4 trajectory: its layout and its slices in ``out`` and in ``ds``, after checking
    that ``out``'s version, replayed, succeeds at its last move and not before."""
    for i, lay in enumerate(layouts):
        r = slice(out.episode_starts[i], out.episode_starts[i + 1])
        w = World(get_game(4), 1, continuous=False)
        w.place([0], [lay])
        ends = [bool(w.move(np.asarray([m]))[0]) for m in out.actions[r]]
        assert ends[-1] and not any(ends[:-1])  # success at the last move, not before
        yield lay, r, slice(ds.episode_starts[i], ds.episode_starts[i + 1])


def test_a_game4_recovery_walks_to_the_next_corner_untrained_then_on_to_the_far_one_trained(tmp_path):
    n = 30
    ds, layouts = _data(n, tmp_path, game=4)
    out, trained = recoveries(ds, layouts, np.random.default_rng(0))
    assert out.n_trajectories == n and len(trained) == len(out.actions) and out.missions == ds.missions
    red, changed = 0, 0
    for lay, r, rec in _game4_versions(out, ds, layouts):
        red += bool(lay.waypoints)
        t = trained[r]
        if t.all():  # green (nothing to visit) or no walk: kept as it was
            np.testing.assert_array_equal(out.actions[r], ds.actions[rec])
            continue
        assert lay.waypoints  # only red trajectories change
        changed += 1
        far, (ys, xs) = tuple(lay.waypoints[0]), np.nonzero(lay.region)
        wrong = next_corner(far, (int(xs[0]), int(ys[0])))
        cells = [tuple(int(v) for v in p) for p in out.positions[r]]
        resume = int(np.argmax(t))
        assert not t[:resume].any() and t[resume:].all()  # one untrained walk, from the start
        assert cells[0] == lay.agent and cells[resume] == wrong and far not in cells[:resume]
        reach = resume + abs(far[0] - wrong[0]) + abs(far[1] - wrong[1])
        assert cells[reach] == far  # on to the far corner by the shortest walk (along the edge) ...
        old = [tuple(int(v) for v in p) for p in ds.positions[rec]]
        np.testing.assert_array_equal(out.actions[r][reach:], ds.actions[rec][old.index(far) :])  # ... then as recorded
    assert red >= n // 3 and changed >= red * 2 // 3


def test_a_game4_goal0_recovery_walks_to_a_wrong_corner_and_goal0_untrained_then_back_trained(tmp_path):
    n = 30
    ds, layouts = _data(n, tmp_path, game=4)
    out, trained = recoveries(ds, layouts, np.random.default_rng(0), corner_mistakes=("goal0",))
    red, changed = 0, 0
    for lay, r, rec in _game4_versions(out, ds, layouts):
        red += bool(lay.waypoints)
        t = trained[r]
        if t.all():
            np.testing.assert_array_equal(out.actions[r], ds.actions[rec])
            continue
        changed += 1
        far, (ys, xs) = tuple(lay.waypoints[0]), np.nonzero(lay.region)
        goal = (int(xs[0]), int(ys[0]))
        wrong = next_corner(far, goal)
        cells = [tuple(int(v) for v in p) for p in out.positions[r]]
        resume = int(np.argmax(t))
        assert not t[:resume].any() and t[resume:].all()  # one untrained walk, from the start ...
        assert cells[0] == lay.agent and wrong in cells[:resume] and far not in cells[:resume]
        assert cells[resume] == goal  # ... by the wrong corner to Goal0, where training resumes
        old = [tuple(int(v) for v in p) for p in ds.positions[rec]]
        leg = len(old) - old.index(far)  # the recorded far corner -> Goal0 leg
        assert cells[resume + leg] == far  # back to the far corner by that leg, reversed ...
        np.testing.assert_array_equal(out.actions[r][resume + leg :], ds.actions[rec][old.index(far) :])  # ... on
    assert red >= n // 3 and changed >= red * 2 // 3
    both, both_trained = recoveries(ds, layouts, np.random.default_rng(0), corner_mistakes=("corner", "goal0"))
    kinds = []
    for i, lay in enumerate(layouts):
        t = both_trained[both.episode_starts[i] : both.episode_starts[i + 1]]
        if not t.all():  # where training resumes: the wrong corner ("corner") or Goal0 ("goal0")
            here = tuple(int(v) for v in both.positions[both.episode_starts[i] + int(np.argmax(t))])
            (ys, xs) = np.nonzero(lay.region)
            goal = (int(xs[0]), int(ys[0]))
            kinds.append("goal0" if here == goal else "corner")
            assert kinds[-1] == "goal0" or here == next_corner(tuple(lay.waypoints[0]), goal)
    assert {"corner", "goal0"} <= set(kinds)  # one of the two drawn per trajectory


def test_game4_recovery_versions_only_where_recover_games_names_it(tmp_path):
    policy = MissionPolicy(SMALL, discrete=True)
    kw = dict(action_type="discrete", seed=0, policy=policy, data_dir=str(tmp_path))
    plain, rec = demonstrations(4, 6, **kw), demonstrations(4, 6, recover=True, **kw)
    assert len(rec) == 2 * len(plain) and not rec.trained.all()
    np.testing.assert_array_equal(rec.groups, np.tile(np.arange(len(plain)), 2))
    budget = AllGamesBudget(recover=("discrete",))
    assert budget.recovers(2, "discrete") and not budget.recovers(4, "discrete")  # Game 2 alone by default
    assert not budget.recovers(2, "continuous")
    assert replace(budget, recover_games=(4,)).recovers(4, "discrete")
