"""tools/detours.py: an agent's extra moves, leg by leg. The discrete expert takes no extra
move on any leg; a walk with a known detour is charged exactly that detour; a random
walker detours; the command runs a saved notebook-08 policy and refuses bad input."""

from __future__ import annotations

import numpy as np
import pytest
from tool_support import RandomMoves, load_tool

from visgail.env.games import get_game
from visgail.learn.evaluate import expert_policy
from visgail.studies.all_games import run_all_games

detours = load_tool("detours")


def _walk(a, b):
    """Cells stood on before each move of an x-then-y walk from ``a`` to ``b``."""
    (x, y), out = a, []
    while (x, y) != tuple(b):
        out.append((x, y))
        x, y = (x + np.sign(b[0] - x), y) if x != b[0] else (x, y + np.sign(b[1] - y))
    return out


@pytest.mark.parametrize("game", [2, 4])
def test_the_discrete_expert_takes_no_extra_move_on_any_leg(game):
    seeds = detours.layout_list(game, 40, "fresh", 0)
    s = detours.detours(expert_policy(seed=0), game, seeds, action_type="discrete")
    assert s["success"] == 1.0 and s["steps"] == s["fewest"]
    parts = [s] if game == 2 else [s["red"], s["green"]]
    assert all(leg["extra"] == 0.0 and leg["detours"] == 0.0 for part in parts for leg in part["legs"])
    if game == 4:
        assert s["red"]["n"] + s["green"]["n"] == 40 and len(s["red"]["legs"]) == 2 and len(s["green"]["legs"]) == 1


def test_a_known_detour_is_charged_to_its_leg():
    layout = get_game(2).sample(np.random.default_rng(3))
    wp1, wp2 = (tuple(int(v) for v in c) for c in layout.waypoints)
    ys, xs = np.nonzero(layout.region)
    goal = (int(xs[0]), int(ys[0]))
    side = (wp1[0] + (1 if wp1[0] < 9 else -1), wp1[1])  # from the first waypoint one cell aside first
    first = _walk(layout.agent, wp1)
    path = first + [wp1] + _walk(side, wp2) + _walk(wp2, goal)
    assert 1 + detours._manhattan(side, wp2) - detours._manhattan(wp1, wp2) == 2  # on this layout: away from wp2
    assert detours.leg_extras(layout, path, len(path), True) == [0, 2, 0]
    assert detours.leg_extras(layout, path, len(path) + 3, True) == [0, 2, 3]  # 3 moves more at the end
    assert detours.leg_extras(layout, first, 300, False) == [None, None, None]  # never reached the waypoint
    assert detours.leg_extras(layout, first + [wp1], 300, False) == [0, None, None]


def test_a_random_walk_detours_on_the_first_leg():
    s = detours.detours(RandomMoves(), 2, detours.layout_list(2, 30, "fresh", 0), action_type="discrete")
    assert s["legs"][0]["extra"] > 10 and s["legs"][0]["detours"] > 0.5 and s["steps"] > s["fewest"]


def test_a_colour_without_layouts_is_reported_as_empty():
    seeds = [s for s in range(40) if not _red(s)][:3]  # green layouts only
    s = detours.detours(expert_policy(seed=0), 4, seeds, action_type="discrete")
    assert s["red"]["n"] == 0 and s["red"]["legs"] == [] and s["green"]["n"] == 3 and s["red_goal_first"] == 0
    assert detours._line("red", s["red"]) == "red: no layout"


def _red(seed: int) -> bool:
    from gymnasium.utils import seeding

    layout = get_game(4).sample(seeding.np_random(seed)[0])
    return any(o.name == "INDICATOR_RED" for o, _, _ in layout.objects)


def test_training_layouts_are_the_demonstrations():
    """``--layouts train`` draws seed s's demonstration layouts: the first non-held-out ones from s * 1000."""
    assert detours.layout_list(2, 500, "train", 1) == detours.layout_seeds(2, 100, start=1000, heldout=False)
    assert detours.layout_list(4, 5, "train", 0) == [0, 1, 2, 3, 4]  # no held-out mission in Game 4


def test_the_command_runs_a_saved_policy(tmp_path, capsys, one_thread):
    run_all_games("concat", 0, budget="quick", games=(2, 4), data_dir=str(tmp_path / "data"), save_dir=str(tmp_path))
    assert detours.main([str(tmp_path / "bc.pt"), "--n", "4", "--greedy", "--expert"]) == 0
    out = capsys.readouterr().out
    assert out.count("(most likely action)") == 2 and "red episodes on Goal0 before the corner" in out
    assert "expert (discrete): n 4, success 100.0%" in out and "failed episodes (the cap): 0, 0%" in out


@pytest.mark.parametrize(
    "args,match",
    [
        ([], "give at least one weights file or --expert"),
        (["--expert", "--games", "12"], r"unknown games \[12\]"),
        (["--expert", "--n", "0"], "--n must be a positive integer"),
        (["--expert", "--seed", "-1"], "--seed must be >= 0"),
        (["nope.pt"], "nope.pt is not a file"),
    ],
)
def test_bad_input_is_refused_before_any_run(args, match, capsys):
    with pytest.raises(SystemExit) as e:
        detours.main(args)
    assert e.value.code == 2 and match.replace("\\", "") in capsys.readouterr().err.replace("\\", "")


def test_order_errors_name_a_target_before_its_turn_and_a_return_to_a_passed_one():
    layout = get_game(2).sample(np.random.default_rng(3))
    wp1, wp2 = (tuple(int(v) for v in c) for c in layout.waypoints)
    ys, xs = np.nonzero(layout.region)
    goal = (int(xs[0]), int(ys[0]))
    in_order = [layout.agent] + [wp1] + [wp2]
    assert detours.order_errors(layout, in_order) == (False, False)
    assert detours.order_errors(layout, [layout.agent, goal, wp1, wp2]) == (True, False)  # the last goal first
    assert detours.order_errors(layout, [layout.agent, wp1, wp2, wp1]) == (False, True)  # back on the first
    assert detours.order_errors(layout, [layout.agent, wp1, wp2, wp2]) == (False, False)  # still on the one just left


def test_the_expert_makes_no_order_error_and_a_random_walk_does():
    seeds = detours.layout_list(2, 30, "fresh", 0)
    s = detours.detours(expert_policy(seed=0), 2, seeds, action_type="discrete")["order"]
    assert s["worst_tenth"] is None and s["detoured"] == 0.0 and s["early"] is None and s["early_others"] < 0.5
    r = detours.detours(RandomMoves(), 2, seeds, action_type="discrete")["order"]
    assert r["detoured"] > 0.9 and r["early"] > 0.5 and 0.1 < r["worst_tenth"] < 1.0
    assert "worst 10% of episodes" in detours._order_line(r)


def _red_layout(agent, goal=(4, 5), far=(9, 0)):
    from visgail.env.constants import Obj
    from visgail.env.games import Layout

    region = np.zeros((10, 10), bool)
    region[goal[1], goal[0]] = True
    return Layout(((Obj.GOAL0, *goal), (Obj.INDICATOR_RED, 0, 5)), agent, (far,), region, "")


def test_another_corner_counts_only_off_the_shortest_way_to_the_far_one():
    """Goal0 at (4, 5), so the far corner is (9, 0): by way of (9, 9) from (9, 3) counts;
    from (0, 3) by way of (0, 0), on a shortest way to (9, 0), does not; nor does a corner
    after the far one, or a straight walk."""
    layout = _red_layout((9, 3))
    straight = _walk((9, 3), (9, 0)) + [(9, 0)]
    assert not detours.other_corner_first(layout, straight)
    assert detours.other_corner_first(layout, _walk((9, 3), (9, 9)) + _walk((9, 9), (9, 0)) + [(9, 0)])
    assert not detours.other_corner_first(layout, straight + _walk((9, 0), (0, 0)) + [(0, 0)])
    assert detours.other_corner_first(layout, _walk((9, 3), (9, 9)) + [(9, 9)])  # never reached the far one
    on_way = _red_layout((0, 3))
    assert not detours.other_corner_first(on_way, _walk((0, 3), (0, 0)) + _walk((0, 0), (9, 0)) + [(9, 0)])


def test_goal0_on_a_middle_row_or_column_is_central():
    def at(x, y):
        return _red_layout((0, 0), goal=(x, y))

    assert detours.CENTRE == (4, 5)
    assert detours.central_goal(at(4, 0)) and detours.central_goal(at(9, 5)) and detours.central_goal(at(5, 5))
    assert not detours.central_goal(at(3, 6)) and not detours.central_goal(at(0, 9))


def test_the_expert_never_goes_to_another_corner_first():
    s = detours.detours(expert_policy(seed=0), 4, detours.layout_list(4, 60, "fresh", 0), action_type="discrete")
    c = s["red_other_corner"]
    assert c["central"]["n"] + c["elsewhere"]["n"] == s["red"]["n"] > 0
    assert c["central"]["other"] == c["elsewhere"]["other"] == 0 and c["central"]["success"] is None
    assert "0 of" in detours._corner_line(c) and "middle row or column" in detours._corner_line(c)


def test_a_failed_game4_episode_is_named_by_what_went_wrong():
    """Goal0 at (4, 5), far corner (9, 0), start (9, 3): by way of (9, 9) is another corner;
    stopping at (9, 1), next to the far corner, a near miss; pacing on Goal0 neither."""
    layout = _red_layout((9, 3))
    assert detours.failure_kind(layout, _walk((9, 3), (9, 9)) + [(9, 9)] * 10) == "other_corner"
    assert detours.failure_kind(layout, _walk((9, 3), (9, 1)) + [(9, 1)] * 10) == "near_miss"
    assert detours.failure_kind(layout, _walk((9, 3), (4, 5)) + [(4, 5), (4, 4)] * 5) == "other"
    green = detours.Layout(layout.objects, layout.agent, (), layout.region, "")
    assert detours.failure_kind(green, [(9, 3)]) == "other"


def test_failures_count_their_share_of_the_steps_and_game4_their_time_by_goal0():
    layout = _red_layout((9, 3))
    pacing = (_walk((9, 3), (4, 5)) + [(4, 5), (4, 4)] * 150)[:300]  # 7 cells to Goal0, then 293 on it or beside it
    done = _walk((9, 3), (9, 0))
    steps, ok = np.array([300, len(done), len(done)]), np.array([False, True, True])
    f = detours.failures(4, [layout] * 3, [pacing, done, done], steps, ok)
    assert f["n"] == 1 and f["steps_share"] == pytest.approx(300 / 306)
    assert f["kinds"] == {"other_corner": 0, "near_miss": 0, "other": 1}
    assert len(pacing) == 300 and f["near_goal0"] == pytest.approx(294 / 300)  # the walk's last cell, (4, 4), too
    none = detours.failures(2, [layout] * 2, [done, done], steps[1:], ok[1:])
    assert none == {"n": 0, "steps_share": 0.0}
    assert "failed episodes (the cap): 1, 98% of all the steps (other corner 0, near miss 0, other 1)" in (
        detours._failure_line(f)
    )
