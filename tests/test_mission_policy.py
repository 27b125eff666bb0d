"""Issue 10's agent: the mission tokenizer, the recurrent FiLM policy, its BC and DAgger."""

import inspect
from dataclasses import replace

import numpy as np
import pytest
import torch
from gymnasium.utils import seeding

from visgail.env.datasets import expert_dataset
from visgail.env.games import CORNERS, GAME_CLASSES, get_game
from visgail.learn.augment import mirror_augment, mirror_mission, transpose_mission
from visgail.learn.bc_restarts import fit_bc
from visgail.learn.mission import MissionEncoder, game_missions, mission_vocab, tokenize
from visgail.learn.mission_bc import Episodes, MissionBCConfig, episode_loss, train_bc
from visgail.learn.mission_env import MissionEnvPolicy, dagger_episodes
from visgail.learn.mission_policy import MissionPolicy, MissionPolicyConfig


def test_tokenizer_splits_digits_and_marks():
    assert tokenize("Go to 2,9") == ["go", "to", "2", ",", "9"]
    assert tokenize("Go to Goal0, then Goal2") == ["go", "to", "goal", "0", ",", "then", "goal", "2"]
    assert tokenize("Go to Top-Left") == ["go", "to", "top", "-", "left"]


def test_vocabulary_covers_missions_of_unseen_layouts():
    vocab = mission_vocab()
    for game in GAME_CLASSES:
        g = get_game(game)
        for s in range(50_000, 50_300):
            vocab.ids_of(g.sample(seeding.np_random(s)[0]).mission)  # raises on an unknown word


def test_unknown_word_is_a_clear_error():
    with pytest.raises(ValueError, match="kitchen"):
        mission_vocab().encode(["Go to the kitchen"])
    with pytest.raises(ValueError, match="sequence"):
        MissionEncoder()("Go to Goal0")


def test_mission_encoder_reads_order():
    enc = MissionEncoder()
    a, b = "Go to Goal0, then Goal1, then Goal2", "Go to Goal1, then Goal0, then Goal2"
    out = enc([a, b, a])
    assert out.shape == (3, enc.out_dim)
    assert torch.equal(out[0], out[2]) and not torch.allclose(out[0], out[1])


def test_forward_takes_the_image_the_mission_and_the_hidden_state_only():
    params = list(inspect.signature(MissionPolicy.forward).parameters)
    assert params == ["self", "images", "missions", "hidden"]


def _frames(n, seed=0):
    from visgail.env.world import World

    world = World(get_game(2), n, continuous=False)
    world.rngs = [seeding.np_random(seed + i)[0] for i in range(n)]
    world.reset_worlds(np.arange(n))
    return torch.from_numpy(world.images()), list(world.missions)


def test_bad_batches_and_hidden_states_are_clear_errors():
    policy = MissionPolicy(discrete=True)
    images, missions = _frames(3)
    with pytest.raises(ValueError, match="missions"):
        policy(images, missions[:2], None)
    with pytest.raises(ValueError, match="hidden"):
        policy(images, missions, torch.zeros(3, 7))
    with pytest.raises(ValueError, match="conditioning"):
        MissionPolicyConfig(conditioning="attention")


@pytest.mark.parametrize("memory", [0, 16])
def test_memory_carries_the_past_and_only_with_a_gru(memory):
    torch.manual_seed(0)
    policy = MissionPolicy(MissionPolicyConfig(memory=memory), discrete=True)
    images, missions = _frames(2)
    first = images[[0, 1]]
    same = images[[0, 0]]
    with torch.no_grad():
        _, h = policy(first, [missions[0]] * 2, None)  # two different pasts
        dist, h2 = policy(same, [missions[0]] * 2, h)  # the same present
    assert h2.shape == (2, memory)
    assert torch.allclose(dist.probs[0], dist.probs[1]) == (memory == 0)


@pytest.mark.parametrize(
    ("context", "film_memory"),
    [(False, "none"), (True, "none"), (True, "state"), (True, "words"), (True, "positions")],
)
def test_truncated_backprop_gives_the_same_loss_as_whole_episodes(context, film_memory):
    torch.manual_seed(0)
    policy = MissionPolicy(MissionPolicyConfig(memory=8, frame_context=context, film_memory=film_memory), discrete=True)
    images, missions = _frames(4)
    cells = policy.prepare(images)
    data = Episodes(cells=cells.repeat(3, 1, 1, 1), actions=torch.tensor([0, 1, 2, 3] * 3),
                    starts=np.array([0, 5, 7, 12]), missions=missions[:3], games=np.full(3, 2))  # fmt: skip
    batch = data.batch(np.arange(3))
    assert batch.mask.sum() == 12 and batch.cells.shape[:2] == (3, 5) and batch.steps is None
    with torch.no_grad():
        whole = episode_loss(policy, batch, tbptt=32)
        cut = episode_loss(policy, batch, tbptt=2)
    assert whole[1] == cut[1] == 12
    assert whole[0] == pytest.approx(cut[0], rel=1e-5)


@pytest.mark.parametrize("schedule", ["constant", "cosine"])
def test_bc_runs_each_epoch_at_its_scheduled_learning_rate(schedule):
    torch.manual_seed(0)
    policy = MissionPolicy(MissionPolicyConfig(memory=8), discrete=True)
    images, missions = _frames(4)
    data = Episodes(cells=policy.prepare(images), actions=torch.tensor([0, 1, 2, 3]), starts=np.array([0, 2, 4]),
                    missions=missions[:2], games=np.full(2, 2))  # fmt: skip
    config = MissionBCConfig(lr=2e-3, lr_schedule=schedule, batch_episodes=2)
    opt = torch.optim.Adam(policy.parameters(), lr=config.lr)
    history = []
    train_bc(policy, data, config, epochs=4, opt=opt, rng=np.random.default_rng(0), history=history, phase="bc")
    want = [2e-3] * 4 if schedule == "constant" else [2e-3, 2e-3 * (1 + 2**-0.5) / 2, 1e-3, 2e-3 * (1 - 2**-0.5) / 2]
    assert [h["lr"] for h in history] == pytest.approx(want)
    assert opt.param_groups[0]["lr"] == pytest.approx(want[-1])  # the last epoch's step ran at it
    assert history[-1]["train_loss"] < history[0]["train_loss"]


def _tiny_episodes():
    images, missions = _frames(8, seed=3)
    cells = MissionPolicy(MissionPolicyConfig(memory=8), discrete=True).prepare(images)
    return Episodes(cells=cells, actions=torch.tensor([0, 1, 2, 3, 3, 2, 1, 0]), starts=np.array([0, 2, 4, 6, 8]),
                    missions=missions[:4], games=np.full(4, 2))  # fmt: skip


def _weights(policy):
    return torch.cat([p.detach().flatten() for p in policy.parameters()])


def test_a_schedule_split_in_two_calls_trains_as_one_call():
    data, config = _tiny_episodes(), MissionBCConfig(lr=2e-3, lr_schedule="cosine", batch_episodes=2)
    runs = []
    for parts in ([(0, 4)], [(0, 1), (1, 3)]):
        torch.manual_seed(0)
        policy = MissionPolicy(MissionPolicyConfig(memory=8), discrete=True)
        opt, rng, history = torch.optim.Adam(policy.parameters(), lr=config.lr), np.random.default_rng(0), []
        for first, n in parts:
            train_bc(policy, data, config, epochs=n, opt=opt, rng=rng, history=history, phase="bc", schedule=(first, 4))
        runs.append((_weights(policy), history))
    assert torch.equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]  # the same epochs, learning rates and losses


def test_fit_bc_with_one_initialisation_is_a_single_seeded_run():
    data, config = _tiny_episodes(), MissionBCConfig(epochs=3, batch_episodes=2, lr_schedule="cosine")
    make = lambda: MissionPolicy(MissionPolicyConfig(memory=8), discrete=True)  # noqa: E731
    history = []
    fit = fit_bc(make, data, config, seed=5, history=history)
    torch.manual_seed(5)
    policy, want = make(), []
    opt = torch.optim.Adam(policy.parameters(), lr=config.lr)
    train_bc(policy, data, config, epochs=3, opt=opt, rng=np.random.default_rng([5, 8]), history=want, phase="bc")
    assert torch.equal(_weights(fit.policy), _weights(policy)) and history == want
    assert fit.chosen == 0 and fit.restart_losses == [want[-1]["train_loss"]]


def test_fit_bc_trains_on_the_initialisation_with_the_lowest_loss_after_its_tried_epochs():
    data = _tiny_episodes()
    config = MissionBCConfig(epochs=4, batch_episodes=2, lr_schedule="cosine", restarts=3, restart_epochs=2)
    make = lambda: MissionPolicy(MissionPolicyConfig(memory=8), discrete=True)  # noqa: E731
    history = []
    fit = fit_bc(make, data, config, seed=2, history=history)
    assert len(fit.restart_losses) == 3 and len(set(fit.restart_losses)) == 3  # three different starts
    assert fit.chosen == int(np.argmin(fit.restart_losses))
    assert [h["epoch"] for h in history] == [0, 1, 2, 3] and history[1]["train_loss"] == min(fit.restart_losses)
    assert [h["lr"] for h in history] == pytest.approx([config.epoch_lr(e, 4) for e in range(4)])
    again = fit_bc(make, data, config, seed=2, history=[])
    assert torch.equal(_weights(again.policy), _weights(fit.policy))  # reproducible from its seed
    averaged = []
    ema = fit_bc(make, data, replace(config, ema_decay=0.9), seed=2, history=averaged)
    assert ema.restart_losses == fit.restart_losses and averaged == history  # the raw weights train alike
    assert not torch.equal(_weights(ema.policy), _weights(fit.policy))  # and the run ends at their average


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"restarts": 0}, "restarts must be a positive integer, got 0"),
        ({"restarts": 2, "restart_epochs": 11}, r"restart_epochs must be at most epochs \(10\), got 11"),
    ],
)
def test_bad_restart_settings_are_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MissionBCConfig(**kwargs)


def test_an_unknown_lr_schedule_is_a_clear_error():
    with pytest.raises(ValueError, match=r"lr_schedule 'linear'.*constant.*cosine"):
        MissionBCConfig(lr_schedule="linear")


def _two_games(seed):
    torch.manual_seed(seed)
    policy = MissionPolicy(MissionPolicyConfig(memory=8), discrete=True)
    images, missions = _frames(7, seed=seed)
    data = Episodes(cells=policy.prepare(images), actions=torch.tensor([0, 1, 2, 3, 3, 2, 1]),
                    starts=np.array([0, 5, 7]), missions=missions[:2], games=np.array([2, 9]))  # fmt: skip
    return policy, data


def test_loss_per_state_weighs_every_trained_state_alike():
    policy, data = _two_games(4)
    assert data.trained_steps(np.array([0, 1])) == 7 and data.trained_steps(np.array([1])) == 2
    still = torch.optim.SGD(policy.parameters(), lr=0.0)  # a step that leaves the gradients to read
    for episode, states in ((0, 5), (1, 2)):
        batch, grads, sums = data.batch(np.array([episode])), [], []
        for per in (None, 3.5):
            total, count = episode_loss(policy, batch, 32, still, per=per)
            grads.append(torch.cat([p.grad.flatten() for p in policy.parameters() if p.grad is not None]))
            sums.append(total)
            assert count == states
        assert sums[1] == pytest.approx(sums[0], rel=1e-6)  # the summed NLL either way
        # per batch, the episode's mean: its states weigh 1/states each; per state, 1/3.5 each
        torch.testing.assert_close(grads[1], grads[0] * (states / 3.5))
    with pytest.raises(ValueError, match="per must be a finite number > 0"):
        episode_loss(policy, data.batch(np.array([0])), 32, per=0.0)
    with pytest.raises(ValueError, match=r"loss_per 'token'.*batch.*state"):
        MissionBCConfig(loss_per="token")


def test_bc_with_loss_per_state_learns_and_differs_from_per_batch():
    runs = {}
    for loss_per in ("batch", "state"):
        policy, data = _two_games(5)
        config = MissionBCConfig(batch_episodes=1, lr=2e-3, loss_per=loss_per)
        opt, history = torch.optim.Adam(policy.parameters(), lr=config.lr), []
        train_bc(policy, data, config, epochs=6, opt=opt, rng=np.random.default_rng(0), history=history, phase="bc")
        assert history[-1]["train_loss"] < history[0]["train_loss"] and all(h["samples"] == 7 for h in history)
        runs[loss_per] = _weights(policy)
    assert not torch.equal(runs["batch"], runs["state"])


def _fit_two_games(config: MissionBCConfig, seed: int, watch=None):
    """6 epochs of ``train_bc`` on ``_two_games(seed)`` with ``config.optimizer``; asserts
    that the loss fell. ``watch(policy, opt)``, if given, runs before training and its value
    is returned beside the policy and its optimiser."""
    policy, data = _two_games(seed)
    opt, history = config.optimizer(policy), []
    watched = None if watch is None else watch(policy, opt)
    train_bc(policy, data, config, epochs=6, opt=opt, rng=np.random.default_rng(0), history=history, phase="bc")
    assert history[-1]["train_loss"] < history[0]["train_loss"]  # it learns
    return policy, opt, watched


def test_weight_decay_makes_the_optimiser_adamw_and_shrinks_the_weights():
    norms = {}
    for wd in (0.0, 0.5):
        policy, opt, _ = _fit_two_games(MissionBCConfig(lr=2e-3, batch_episodes=1, weight_decay=wd), 6)
        assert (
            type(opt) is (torch.optim.AdamW if wd else torch.optim.Adam) and opt.param_groups[0]["weight_decay"] == wd
        )
        norms[wd] = float(_weights(policy).norm())
    assert norms[0.5] < norms[0.0]  # the same start and batches, pulled towards 0
    for bad in (-0.1, float("nan")):
        with pytest.raises(ValueError, match="weight_decay must be a finite number >= 0"):
            MissionBCConfig(weight_decay=bad)


def _record_grad_norms(policy: MissionPolicy, opt: torch.optim.Optimizer) -> list[float]:
    """The L2 norm over ``policy``'s gradients as each of ``opt``'s steps starts."""
    norms: list[float] = []

    def record(*_):
        norms.append(float(torch.cat([p.grad.flatten() for p in policy.parameters() if p.grad is not None]).norm()))

    opt.register_step_pre_hook(record)
    return norms


def test_max_grad_norm_clips_each_steps_gradient_and_learns():
    seen = {}
    for clip in (0.0, 0.05):
        config = MissionBCConfig(lr=2e-3, batch_episodes=1, max_grad_norm=clip)
        _, _, seen[clip] = _fit_two_games(config, 7, watch=_record_grad_norms)
    assert max(seen[0.0]) > 0.05  # unclipped, the gradients are larger than the bound
    assert max(seen[0.05]) <= 0.05 * (1 + 1e-5)
    for bad in (-1.0, float("inf")):
        with pytest.raises(ValueError, match="max_grad_norm must be a finite number >= 0"):
            MissionBCConfig(max_grad_norm=bad)


def test_env_policy_resets_each_worlds_state_at_its_episode_start():
    import gymnasium as gym

    from visgail.env.registry import GAMES

    torch.manual_seed(0)
    agent = MissionEnvPolicy(MissionPolicy(MissionPolicyConfig(memory=8), discrete=True), seed=0)
    env = gym.make_vec(GAMES[1], num_envs=3, vectorization_mode="vector_entry_point", obs_type="image",
                       action_type="discrete", max_steps=2)  # fmt: skip
    env.reset(seed=0)
    every = np.arange(3)
    env.step(agent.act(env, every))
    assert agent.hidden.abs().sum() > 0
    env.step(agent.act(env, every))  # the cap: every world starts a new episode
    before = agent.hidden.clone()
    agent.act(env, every[:1])
    assert not torch.equal(agent.hidden[0], before[0])  # world 0 stepped from a zero state ...
    assert torch.equal(agent.hidden[1:], before[1:])  # ... the others untouched
    env.close()


def test_dagger_episodes_are_labelled_by_the_expert_and_skip_excluded_layouts():
    torch.manual_seed(0)
    policy = MissionPolicy(MissionPolicyConfig(memory=8), discrete=True)
    config = MissionBCConfig(dagger_envs=4, dagger_steps=6)
    gen = torch.Generator().manual_seed(0)
    eps = dagger_episodes(policy, 8, config, seed=3, gen=gen)
    assert eps.lengths.sum() == 24 and len(eps.cells) == 24 and eps.actions.dtype == torch.int64
    banned = {m for m in eps.missions[:2]}
    some = dagger_episodes(policy, 8, config, seed=3, gen=torch.Generator().manual_seed(0),
                           exclude=lambda lay: lay.mission in banned)  # fmt: skip
    assert not banned & set(some.missions) and some.lengths.sum() < 24


def test_mirrored_missions_name_the_mirrored_target():
    for m in set(game_missions(8, 100)):
        x, y = map(int, m.removeprefix("Go to ").split(","))
        assert mirror_mission(8, m, flip_x=True, flip_y=False) == f"Go to {9 - x},{y}"
        assert mirror_mission(8, m, flip_x=True, flip_y=True) == f"Go to {9 - x},{9 - y}"
    for name, (x, y) in CORNERS.items():
        mirrored = mirror_mission(7, f"Go to {name}", flip_x=True, flip_y=True).removeprefix("Go to ")
        assert CORNERS[mirrored] == (9 - x, 9 - y)
    assert mirror_mission(11, "Go to the west half", flip_x=True, flip_y=False) == "Go to the east half"
    assert mirror_mission(6, "Go to 2 tiles left, 1 tile up from Goal0", flip_x=True, flip_y=True) == (
        "Go to 2 tiles right, 1 tile down from Goal0"
    )
    for game in GAME_CLASSES:  # every mirror image is a mission of the game, and flips undo themselves
        known = set(game_missions(game, 2000))
        for m in set(game_missions(game, 100)):
            for fx, fy in ((True, False), (False, True), (True, True)):
                mm = mirror_mission(game, m, flip_x=fx, flip_y=fy)
                assert mm in known and mirror_mission(game, mm, flip_x=fx, flip_y=fy) == m


def test_transposed_missions_name_the_transposed_target():
    assert transpose_mission(5, "Go to the tile left of Goal0") == "Go to the tile above Goal0"
    assert (
        transpose_mission(6, "Go to 2 tiles left, 1 tile up from Goal0") == "Go to 1 tile left, 2 tiles up from Goal0"
    )
    assert transpose_mission(6, "Go to 1 tile right, 3 tiles down from Goal0") == (
        "Go to 3 tiles right, 1 tile down from Goal0"
    )
    assert transpose_mission(11, "Go to the west half") == "Go to the north half"
    for name, (x, y) in CORNERS.items():
        assert CORNERS[transpose_mission(7, f"Go to {name}").removeprefix("Go to ")] == (y, x)
    for game in GAME_CLASSES:  # every transposed mission is a mission of the game; twice is once undone
        known = set(game_missions(game, 2000))
        for m in set(game_missions(game, 100)):
            assert transpose_mission(game, m) in known and transpose_mission(game, transpose_mission(game, m)) == m
    # the 8 copies of a Game 8 dataset: each expert episode's last move ends on the cell its
    # mission names (positions are before each move; moves LEFT, UP, RIGHT, DOWN)
    ds = expert_dataset(8, 6, obs_type="image", action_type="discrete", seed=11, progress=False)
    eight = mirror_augment(ds, transpose=True)
    assert eight.n_trajectories == 48 and eight.missions[:24] == mirror_augment(ds).missions
    moves = np.array([(-1, 0), (0, -1), (1, 0), (0, 1)])
    for e in range(eight.n_trajectories):
        row = eight.episode_starts[e + 1] - 1
        end = np.round(eight.positions[row]).astype(int) + moves[eight.actions[row]]
        x, y = map(int, eight.missions[e].removeprefix("Go to ").split(","))
        assert eight.successes[e] and tuple(end) == (x, y), (e, eight.missions[e], end)


def test_a_non_positive_nearest_gain_is_a_clear_error():
    with pytest.raises(ValueError, match="nearest_gain"):
        MissionPolicyConfig(nearest_gain=0.0)


@pytest.mark.parametrize("bad", [dict(memory=0), dict(conditioning="concat", frame_context=False)])
@pytest.mark.parametrize("film_memory", ["state", "words", "positions"])
def test_film_memory_needs_film_and_a_memory(bad, film_memory):
    with pytest.raises(ValueError, match="film_memory.*film.*memory"):
        MissionPolicyConfig(film_memory=film_memory, **bad)
    with pytest.raises(ValueError, match=r"unknown film_memory 'yes'.*\['none', 'state', 'words', 'positions'\]"):
        MissionPolicyConfig(film_memory="yes")


def test_with_film_memory_the_past_changes_what_the_score_maps_light():
    torch.manual_seed(0)
    images, missions = _frames(2)
    for film_memory in ("none", "state", "words", "positions"):
        policy = MissionPolicy(MissionPolicyConfig(memory=8, film_memory=film_memory), discrete=True)
        cells = policy.prepare(images[[0, 0]])
        hidden = torch.stack([torch.zeros(8), torch.randn(8) * 3])  # two pasts, the same frame
        with torch.no_grad():
            raw = policy.score_maps(cells, policy.read([missions[0]] * 2), hidden)
        assert torch.equal(raw[0], raw[1]) == (film_memory == "none")
    with pytest.raises(ValueError, match="hidden state"):
        policy.score_maps(cells, policy.read([missions[0]] * 2))


def test_the_word_pointer_reads_the_word_the_state_points_at():
    torch.manual_seed(0)
    policy = MissionPolicy(MissionPolicyConfig(memory=8, film_memory="words"), discrete=True)
    mission = policy.read(["Go to Goal2, then Goal0, then Goal1", "Go to Goal0"])
    assert mission.mask.tolist()[1] == [True] * 4 + [False] * 8  # go to goal 0 | padding
    with torch.no_grad():
        policy.word_query.weight.zero_()
        policy.word_query.bias.zero_()
        even = policy.pointed_word(mission, torch.zeros(2, 8))  # no preference: the mean word
    assert torch.allclose(even[0], mission.words[0].mean(0), atol=1e-6)
    assert torch.allclose(even[1], mission.words[1, :4].mean(0), atol=1e-6)  # padding ignored


def test_the_position_pointer_points_by_position_whatever_the_words():
    torch.manual_seed(0)
    orders = ["Go to Goal2, then Goal0, then Goal1", "Go to Goal1, then Goal2, then Goal0"]
    hidden = torch.randn(1, 8).expand(2, 8)  # one past, two orders
    weights = {}
    for film_memory in ("words", "positions"):
        policy = MissionPolicy(MissionPolicyConfig(memory=8, film_memory=film_memory), discrete=True)
        mission = policy.read(orders)
        with torch.no_grad():
            weights[film_memory] = policy.pointer_weights(mission, hidden)
            pointed = policy.pointed_word(mission, hidden)
        assert torch.allclose(weights[film_memory].sum(1), torch.ones(2))
        expected = (weights[film_memory].unsqueeze(-1) * mission.words).sum(1)
        assert torch.allclose(pointed, expected, atol=1e-6)
    assert torch.allclose(weights["positions"][0], weights["positions"][1], atol=1e-6)  # the same positions
    assert not torch.allclose(weights["words"][0], weights["words"][1], atol=1e-3)  # the words move it


def test_film_summary_dropout_zeroes_films_summary_for_the_drawn_episodes_in_training_only():
    torch.manual_seed(0)
    config = MissionPolicyConfig(memory=8, film_memory="positions", film_summary_dropout=0.5)
    policy = MissionPolicy(config, discrete=True)
    plain = MissionPolicy(MissionPolicyConfig(memory=8, film_memory="positions"), discrete=True)
    plain.load_state_dict(policy.state_dict())
    images, missions = _frames(6)
    cells, hidden = policy.prepare(images).unsqueeze(1), torch.zeros(6, 8)
    mission = policy.read(missions)
    with torch.no_grad():
        policy.eval(), plain.eval()
        assert torch.equal(policy.unroll(cells, mission, hidden)[0], plain.unroll(cells, mission, hidden)[0])
        policy.train(), plain.train()
        torch.manual_seed(1)
        keep = (torch.rand(6, 1) >= 0.5).float()  # the draw unroll makes next
        torch.manual_seed(1)
        dropped = policy.unroll(cells, mission, hidden)[0]
        expected = plain.unroll(cells, mission._replace(film_summary=mission.summary * keep), hidden)[0]
        assert 0 < keep.sum() < 6  # some episodes dropped, some kept
        assert torch.equal(dropped, expected)
        kept = plain.unroll(cells, mission, hidden)[0]
        rows = keep[:, 0].bool()
        assert torch.equal(dropped[rows], kept[rows]) and not torch.allclose(dropped[~rows], kept[~rows])
    for bad, match in [(dict(film_summary_dropout=1.0), r"\[0, 1\)"), (dict(film_summary_dropout=-0.1), r"\[0, 1\)"),
                       (dict(film_memory="state"), "needs a pointer")]:  # fmt: skip
        with pytest.raises(ValueError, match=match):
            MissionPolicyConfig(**{"memory": 8, "film_memory": "positions", "film_summary_dropout": 0.5, **bad})


def test_film_summary_dropout_games_drops_only_the_named_games_episodes():
    torch.manual_seed(0)
    config = MissionPolicyConfig(memory=8, film_memory="positions", film_summary_dropout=0.5,
                                 film_summary_dropout_games=(2,))  # fmt: skip
    policy = MissionPolicy(config, discrete=True).train()
    plain = MissionPolicy(MissionPolicyConfig(memory=8, film_memory="positions"), discrete=True).train()
    plain.load_state_dict(policy.state_dict())
    images, missions = _frames(6)
    games = [2, 4, 2, 4, 2, 4]
    cells, hidden = policy.prepare(images).unsqueeze(1), torch.zeros(6, 8)
    mission = policy.read(missions, games)
    assert mission.droppable.tolist() == [True, False] * 3
    with torch.no_grad():
        torch.manual_seed(3)
        draw = torch.rand(6, 1) >= 0.5  # the draw unroll makes next
        keep = (draw | ~mission.droppable[:, None]).float()
        torch.manual_seed(3)
        dropped = policy.unroll(cells, mission, hidden)[0]
        expected = plain.unroll(cells, mission._replace(film_summary=mission.summary * keep), hidden)[0]
        assert not draw[1::2].all() and keep[1::2].all()  # a Game 4 episode drawn, and kept
        assert not keep[::2].all()  # a Game 2 episode dropped
        assert torch.equal(dropped, expected)
        with pytest.raises(ValueError, match="games=..."):
            policy.unroll(cells, policy.read(missions), hidden)  # no games in training
        policy.eval()
        policy.unroll(cells, policy.read(missions), hidden)  # evaluation needs none
    with pytest.raises(ValueError, match="each of the 6 missions"):
        policy.read(missions, games[:5])
    data = Episodes(cells=policy.prepare(images).repeat(2, 1, 1, 1), actions=torch.tensor([0, 1, 2, 3] * 3),
                    starts=np.array([0, 5, 7, 12]), missions=missions[:3], games=np.array([2, 4, 2]))  # fmt: skip
    batch = data.batch(np.array([2, 1]))
    assert batch.games.tolist() == [2, 4]  # episode_loss hands them to read in training
    policy.train()
    episode_loss(policy, batch, 2, torch.optim.Adam(policy.parameters(), lr=1e-3))
    match = r"film_summary_dropout_games must be a tuple of game numbers from \[1, 2, .*, 11\]"
    for bad in [(0,), (12,), 2, "2", (2.0,)]:
        with pytest.raises(ValueError, match=match):
            MissionPolicyConfig(memory=8, film_memory="positions", film_summary_dropout=0.5,
                                film_summary_dropout_games=bad)  # fmt: skip
    with pytest.raises(ValueError, match="needs film_summary_dropout > 0"):
        MissionPolicyConfig(memory=8, film_memory="positions", film_summary_dropout_games=(2,))


def test_frame_context_needs_film():
    with pytest.raises(ValueError, match="frame_context.*film"):
        MissionPolicyConfig(frame_context=True, conditioning="concat")


@pytest.mark.parametrize("context", [False, True])
def test_with_frame_context_one_cell_changes_every_cells_scores(context):
    torch.manual_seed(0)
    policy = MissionPolicy(MissionPolicyConfig(frame_context=context), discrete=True)
    images, missions = _frames(1)
    cells = policy.prepare(images).repeat(2, 1, 1, 1)
    cells[1, :, 0, 0] = torch.tensor([1.0, -1.0, 1.0])  # another colour in the top-left cell only
    with torch.no_grad():
        raw = policy.score_maps(cells, policy.read(missions * 2))  # (2, K, 100)
    others = raw[:, :, 1:]  # every cell but the changed one
    assert not torch.equal(raw[0, :, 0], raw[1, :, 0])
    assert torch.equal(others[0], others[1]) == (not context)


@pytest.mark.parametrize("film_memory", ["none", "state", "words", "positions"])
def test_acting_step_by_step_equals_unrolling_the_episode(film_memory):
    torch.manual_seed(0)
    policy = MissionPolicy(MissionPolicyConfig(memory=8, film_memory=film_memory), discrete=True)
    assert policy.initial_state(2).shape == (2, 8)
    images, missions = _frames(3)
    cells = policy.prepare(images)
    steps = torch.stack([cells[[0, 1]], cells[[2, 0]], cells[[1, 1]]], dim=1)  # (2 episodes, 3 steps)
    with torch.no_grad():
        out, state = policy.unroll(steps, policy.read(missions[:2]), policy.initial_state(2))
        hidden = None
        for t in range(3):
            dist, hidden = policy(steps[:, t], missions[:2], hidden)
            assert torch.allclose(dist.logits, policy.distribution(out[:, t]).logits, atol=1e-5)
    assert torch.allclose(hidden, state, atol=1e-6)


def test_repeated_states_show_each_episode_at_another_pace_and_train_the_same_actions():
    policy = MissionPolicy(MissionPolicyConfig(memory=8), discrete=True)
    images, missions = _frames(4)
    cells = policy.prepare(images)
    data = Episodes(cells=cells.repeat(3, 1, 1, 1), actions=torch.tensor([0, 1, 2, 3] * 3),
                    starts=np.array([0, 5, 7, 12]), missions=missions[:3], games=np.full(3, 2))  # fmt: skip
    plain = data.batch(np.arange(3))
    slow = data.batch(np.arange(3), repeat=0.5, rng=np.random.default_rng(0))
    assert torch.equal(slow.cells, plain.cells) and slow.missions == plain.missions  # each state stored once
    assert slow.steps.shape == slow.mask.shape and slow.mask.shape[1] > plain.mask.shape[1]
    framewise = slow.framewise()
    shown = framewise.cells  # (3, T, ...) the frame of every step
    assert framewise.steps is None and plain.framewise() is plain
    for j in range(3):
        real, n = slow.mask[j], int(plain.mask[j].sum())
        assert int(real.sum()) == n
        assert torch.equal(shown[j][real], plain.cells[j][:n])  # the same states, in order ...
        assert torch.equal(slow.actions[j][real], plain.actions[j][plain.mask[j]])  # ... and actions, trained once
        last = int(np.flatnonzero(real.numpy())[-1])
        for t in np.flatnonzero(~real[:last].numpy()):  # a copy shows the state its action is for
            assert slow.steps[j, t] == slow.steps[j, t + int(np.argmax(real[t:].numpy()))]
    # Stored once or shown frame by frame, the loss is the same, whole or cut into chunks.
    for film_memory in ("none", "state", "words"):
        torch.manual_seed(0)
        policy = MissionPolicy(MissionPolicyConfig(memory=8, film_memory=film_memory), discrete=True)
        with torch.no_grad():
            ref = episode_loss(policy, framewise, tbptt=32)
            for tbptt in (32, 3):
                got = episode_loss(policy, slow, tbptt=tbptt)
                assert got[1] == ref[1] == 12 and got[0] == pytest.approx(ref[0], rel=1e-5)
    with pytest.raises(ValueError, match=r"repeat_states must be in \[0, 1\)"):
        MissionBCConfig(repeat_states=1.0)
    with pytest.raises(ValueError, match="repeat=0.5 needs rng"):
        data.batch(np.arange(3), repeat=0.5)
