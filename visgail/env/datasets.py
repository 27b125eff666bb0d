"""Expert datasets (Sections 3.1 and 4.2): N heading-following trajectories of a game.

A dataset is generated in one batch of ``N`` worlds, world ``i`` seeded with ``seed + i``
(so trajectory ``i`` does not depend on ``N``'s other worlds except through the expert's
noise, which comes from one generator seeded by ``(seed, 1)``). Each world contributes
exactly its first episode. Files are compressed ``.npz`` archives carrying a format tag
and the generating parameters; they are written atomically and checked when loaded.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from visgail import paths
from visgail.atomic import atomic_write
from visgail.env.constants import MAX_STEPS
from visgail.env.expert import DEFAULT_NOISE_STD, Expert, find_world, heading_actions, shortening_moves
from visgail.env.games import get_game
from visgail.env.registry import GAMES

FORMAT = "visgail-expert-dataset"
VERSION = 1


class DatasetError(ValueError):
    """A dataset file is missing, unreadable, not ours, or not what was asked for."""


@dataclass(frozen=True)
class DatasetMeta:
    """The parameters that generated a dataset; two equal metas give equal datasets."""

    game: int
    obs_type: str
    action_type: str
    n_trajectories: int
    seed: int
    noise_std: float
    goal_pos: tuple[int, int] | None
    spawn_radius: float | None
    max_steps: int
    clean_labels: bool = False
    """Whether ``actions`` are the expert's noise-free moves at the visited states (DART)
    rather than the noisy moves it took; files written before this field read ``False``."""
    keep_shortening: bool = False
    """With ``clean_labels`` (discrete moves): whether a move the noisy expert took that
    brought it nearer its target kept its own label, only the others being relabelled;
    files written before this field read ``False``."""


@dataclass(frozen=True)
class ExpertDataset:
    """Expert trajectories, concatenated.

    Attributes:
        observations: ``(T, *obs_shape)`` uint8, the state before ``actions[t]``.
        actions: ``(T, 2)`` float32 in ``[-1, 1]`` (continuous) or ``(T,)`` int64.
        positions: ``(T, 2)`` float32, the agent's ``(x, y)`` in each observation.
        episode_starts: ``(N + 1,)`` int64 offsets: trajectory ``i`` is rows
            ``episode_starts[i]:episode_starts[i + 1]``.
        successes: ``(N,)`` bool, whether trajectory ``i`` reached its goal.
        missions: ``N`` mission texts.
        meta: how it was generated.
    """

    observations: np.ndarray
    actions: np.ndarray
    positions: np.ndarray
    episode_starts: np.ndarray
    successes: np.ndarray
    missions: tuple[str, ...]
    meta: DatasetMeta

    @property
    def n_trajectories(self) -> int:
        return len(self.successes)

    @property
    def lengths(self) -> np.ndarray:
        """``(N,)`` steps of each trajectory."""
        return np.diff(self.episode_starts)

    def summary(self) -> dict[str, float | int]:
        """``n_trajectories``, ``n_states`` (rows), ``mean_length`` (steps) and
        ``success_rate`` (the fraction of trajectories that reached their goal): the
        ``data`` block of a results file."""
        return {
            "n_trajectories": self.n_trajectories,
            "n_states": int(len(self.observations)),
            "mean_length": float(self.lengths.mean()),
            "success_rate": float(self.successes.mean()),
        }

    def trajectory(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Observations and actions of trajectory ``i``."""
        a, b = self.episode_starts[i], self.episode_starts[i + 1]
        return self.observations[a:b], self.actions[a:b]


def generate_dataset(
    game: int,
    n_trajectories: int,
    *,
    obs_type: str,
    action_type: str,
    seed: int,
    noise_std: float = DEFAULT_NOISE_STD,
    goal_pos: tuple[int, int] | None = None,
    spawn_radius: float | None = None,
    max_steps: int = MAX_STEPS,
    clean_labels: bool = False,
    keep_shortening: bool = False,
    progress: bool = False,
) -> ExpertDataset:
    """Roll out the noisy expert once in each of ``n_trajectories`` random layouts.

    ``actions[t]`` is the move the expert took (its heading plus noise of std
    ``noise_std``), or with ``clean_labels`` its noise-free move in the same state: DART
    (Laskey et al. 2017, "DART: Noise Injection for Robust Imitation Learning"), where the
    noise widens the states visited and the labels stay the supervisor's. The rollouts, and
    so ``observations``, are the same either way. With ``keep_shortening`` too (discrete
    moves only), a move the expert took that brought it one cell nearer its target (one of
    the fewest-move choices, ``visgail.env.expert.shortening_moves``) keeps its own label
    and only the others get the noise-free move: the labels then agree with the moves the
    rollout shows wherever the noise did not push the expert off its shortest way."""
    get_game(game)
    if keep_shortening and not (clean_labels and action_type == "discrete"):
        raise ValueError(
            f"keep_shortening=True needs clean_labels=True and action_type='discrete', "
            f"got clean_labels={clean_labels!r}, action_type={action_type!r}"
        )
    if isinstance(n_trajectories, bool) or not isinstance(n_trajectories, (int, np.integer)) or n_trajectories < 1:
        raise ValueError(f"n_trajectories must be a positive integer, got {n_trajectories!r}")
    env = gym.make_vec(
        GAMES[game],
        num_envs=int(n_trajectories),
        vectorization_mode="vector_entry_point",
        obs_type=obs_type,
        action_type=action_type,
        max_steps=max_steps,
        goal_pos=goal_pos,
        spawn_radius=spawn_radius,
    )
    expert = Expert(noise_std=noise_std, seed=[seed, 1])
    obs, info = env.reset(seed=seed)
    missions = tuple(str(m) for m in info["mission"])
    active = np.ones(n_trajectories, dtype=bool)
    successes = np.zeros(n_trajectories, dtype=bool)
    chunks_obs, chunks_act, chunks_pos, chunks_world = [], [], [], []
    world_state = find_world(env)
    bar = tqdm(total=n_trajectories, desc=f"expert data, game {game}", disable=not progress, unit="traj")
    while active.any():
        label = heading_actions(world_state) if clean_labels else None
        act = expert(env)
        if keep_shortening:
            label = np.where(shortening_moves(world_state, act), act, label)
        chunks_obs.append(obs[active])
        chunks_act.append((act if label is None else label)[active])
        chunks_pos.append(world_state.agent[active].astype(np.float32))
        chunks_world.append(np.nonzero(active)[0])
        obs, _, terminated, truncated, info = env.step(act)
        ended = active & (terminated | truncated)
        successes[ended] = terminated[ended]
        active &= ~ended
        bar.update(int(ended.sum()))
    bar.close()
    env.close()
    world = np.concatenate(chunks_world)
    order = np.argsort(world, kind="stable")  # group rows by world, keeping time order
    counts = np.bincount(world, minlength=n_trajectories)
    meta = DatasetMeta(
        int(game),
        obs_type,
        action_type,
        int(n_trajectories),
        int(seed),
        float(noise_std),
        None if goal_pos is None else (int(goal_pos[0]), int(goal_pos[1])),
        None if spawn_radius is None else float(spawn_radius),
        int(max_steps),
        bool(clean_labels),
        bool(keep_shortening),
    )
    return ExpertDataset(
        observations=np.concatenate(chunks_obs)[order],
        actions=np.concatenate(chunks_act)[order],
        positions=np.concatenate(chunks_pos)[order],
        episode_starts=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
        successes=successes,
        missions=missions,
        meta=meta,
    )


def save_dataset(dataset: ExpertDataset, path: str | Path) -> Path:
    """Write ``dataset`` to ``path`` (``.npz``) atomically: a crash leaves no partial file."""
    path = Path(path)
    header = json.dumps({"format": FORMAT, "version": VERSION, "meta": asdict(dataset.meta)})
    with atomic_write(path) as f:
        np.savez_compressed(
            f,
            header=np.array(header),
            observations=dataset.observations,
            actions=dataset.actions,
            positions=dataset.positions,
            episode_starts=dataset.episode_starts,
            successes=dataset.successes,
            missions=np.array(dataset.missions, dtype=np.str_),
        )
    return path


def load_dataset(path: str | Path, *, expect: dict | None = None) -> ExpertDataset:
    """Read a dataset written by ``save_dataset``; ``expect`` maps ``DatasetMeta`` field
    names to required values. Raises ``DatasetError`` saying what is wrong."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"no expert dataset at {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as e:
        raise DatasetError(f"{path} is not a readable dataset (truncated or corrupt?): {e}") from e
    need = {"header", "observations", "actions", "positions", "episode_starts", "successes", "missions"}
    if not need <= arrays.keys():
        raise DatasetError(f"{path} is not a visgail expert dataset: missing {sorted(need - arrays.keys())}")
    try:
        header = json.loads(str(arrays["header"]))
        assert header["format"] == FORMAT
    except Exception as e:
        raise DatasetError(f"{path} is not a visgail expert dataset (bad header)") from e
    if header["version"] != VERSION:
        raise DatasetError(f"{path} has dataset version {header['version']}, this code reads {VERSION}")
    m = header["meta"]
    m["goal_pos"] = None if m["goal_pos"] is None else tuple(m["goal_pos"])
    m.setdefault("clean_labels", False)  # written before DART labels existed
    m.setdefault("keep_shortening", False)  # written before that option existed
    meta = DatasetMeta(**m)
    starts, obs, act = arrays["episode_starts"], arrays["observations"], arrays["actions"]
    n = meta.n_trajectories
    if starts.shape != (n + 1,) or starts[0] != 0 or starts[-1] != len(obs) or (np.diff(starts) < 1).any():
        raise DatasetError(f"{path}: episode offsets do not match {n} trajectories of {len(obs)} steps")
    if (
        len(act) != len(obs)
        or len(arrays["positions"]) != len(obs)
        or arrays["successes"].shape != (n,)
        or arrays["missions"].shape != (n,)
    ):
        raise DatasetError(f"{path}: arrays disagree in length")
    for key, want in (expect or {}).items():
        if key not in m:
            raise ValueError(f"unknown dataset field {key!r} in expect: choose from {sorted(m)}")
        have = getattr(meta, key)
        if (tuple(want) if isinstance(want, list) else want) != have:
            raise DatasetError(f"{path} has {key}={have!r}, expected {want!r}")
    return ExpertDataset(
        obs, act, arrays["positions"], starts, arrays["successes"], tuple(str(s) for s in arrays["missions"]), meta
    )


def expert_dataset(
    game: int,
    n_trajectories: int,
    *,
    obs_type: str,
    action_type: str,
    seed: int,
    directory: str | Path | None = None,
    progress: bool = True,
    **options,
) -> ExpertDataset:
    """Load the dataset with these parameters from ``directory`` (default
    ``visgail.paths.DATA``), generating and saving it first if it is not there."""
    ds_args = dict(obs_type=obs_type, action_type=action_type, seed=seed, **options)
    tag = "_".join(f"{k}-{v}" for k, v in sorted(ds_args.items()) if v is not None and v is not False)
    tag = tag.replace(" ", "")  # False (clean_labels' default) is left out: older files keep their names
    path = Path(directory or paths.DATA) / f"game{game}_n{n_trajectories}_{tag}.npz"
    if path.exists():
        want = {"game": game, "n_trajectories": n_trajectories, **{k: v for k, v in ds_args.items()}}
        try:
            return load_dataset(path, expect=want)
        except DatasetError:
            pass  # stale or damaged cache: regenerate from the seed below
    ds = generate_dataset(game, n_trajectories, progress=progress, **ds_args)
    save_dataset(ds, path)
    return ds
