import gymnasium as gym
import pytest

import visgail


def test_games_registered_in_paper_order():
    assert list(visgail.GAMES) == list(range(1, 12))
    for gid in visgail.GAMES.values():
        assert gid in gym.registry


@pytest.mark.parametrize("bad", [0, 12, "1", 1.0, True])
def test_unknown_game_is_refused(bad):
    with pytest.raises(ValueError, match="unknown game"):
        visgail.get_game(bad)
