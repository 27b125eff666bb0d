"""The batched world: ``B`` independent layouts of one game, stepped at once in numpy.

This is the one implementation of the rules; ``visgail.env.maze_env`` wraps it as a gymnasium
``Env`` (``B = 1``) and as a ``VectorEnv``. Each world owns its ``np.random.Generator``,
so world ``i`` of a batch seeded with ``s`` draws the same layouts as a single
environment seeded with ``s + i`` (gymnasium's ``SyncVectorEnv`` convention).

Dynamics (Section 3.4). Discrete: action ``a`` moves the agent one cell by
``ACTION_DELTAS[a]``; a move off the grid leaves it in place. Continuous: the action
``(dx, dy)`` in ``[-1, 1]^2`` is added to the real position, which is then clipped to
``[0, 9]^2``; the agent is in the cell its position rounds to (halves round up).
After each move the next waypoint counts as visited when the agent is in its cell; the
episode succeeds once all waypoints are visited and the agent is in the region.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from visgail.env.constants import ACTION_DELTAS, GRID_SIZE, MAX_STEPS, Obj
from visgail.env.games import Cell, Game, Layout
from visgail.env.render import draw_agents, render_static


def cell_of(positions: np.ndarray) -> np.ndarray:
    """``(B, 2)`` integer cells of real positions (round half up, clipped to the grid)."""
    return np.clip(np.floor(positions + 0.5), 0, GRID_SIZE - 1).astype(np.int64)


class World:
    """``B`` worlds of one game.

    State arrays (``B`` rows each): ``static`` ``(B, H, W, O)`` uint8, the many-hot
    state without the agent; ``agent`` ``(B, 2)`` float64 position ``(x, y)``;
    ``waypoints`` ``(B, K, 2)`` int64 with ``n_waypoints`` ``(B,)`` used; ``progress``
    ``(B,)`` waypoints visited so far; ``region`` ``(B, H, W)`` bool; ``steps`` ``(B,)``
    moves taken this episode; ``missions`` and ``layouts`` lists of length ``B``.
    """

    def __init__(
        self,
        game: Game,
        num_worlds: int,
        *,
        continuous: bool,
        max_steps: int = MAX_STEPS,
        goal_pos: Cell | None = None,
        spawn_radius: float | None = None,
        image_scale: int = 1,
    ) -> None:
        self.game = game
        self.num_worlds = num_worlds
        self.continuous = continuous
        self.max_steps = max_steps
        self.goal_pos = goal_pos
        self.spawn_radius = spawn_radius
        self.image_scale = image_scale
        n, g, o, k = num_worlds, GRID_SIZE, len(game.objects), max(game.max_waypoints, 1)
        self.static = np.zeros((n, g, g, o), dtype=np.uint8)
        self.agent = np.zeros((n, 2), dtype=np.float64)
        self.waypoints = np.zeros((n, k, 2), dtype=np.int64)
        self.n_waypoints = np.zeros(n, dtype=np.int64)
        self.progress = np.zeros(n, dtype=np.int64)
        self.region = np.zeros((n, g, g), dtype=bool)
        self.steps = np.zeros(n, dtype=np.int64)
        self.missions: list[str] = [""] * n
        self.layouts: list[Layout | None] = [None] * n
        self.rngs: list[np.random.Generator] = [np.random.default_rng(i) for i in range(n)]
        self._background: np.ndarray | None = None  # frames without the agent, rendered once per layout

    # -- layouts -------------------------------------------------------------------
    def reset_worlds(self, index: Sequence[int] | np.ndarray) -> None:
        """Draw a new layout for each world in ``index`` from its own generator."""
        index = np.asarray(index, dtype=np.int64)
        draw = self.game.sample
        layouts = [draw(self.rngs[i], goal_pos=self.goal_pos, spawn_radius=self.spawn_radius) for i in index]
        self.place(index, layouts)

    def place(self, index: Sequence[int] | np.ndarray, layouts: Sequence[Layout]) -> None:
        """Start world ``index[k]`` on ``layouts[k]`` (a layout of this world's game), as
        ``reset_worlds`` does with the layouts it draws; the worlds' generators are untouched."""
        index = np.asarray(index, dtype=np.int64)
        if len(layouts) != len(index):
            raise ValueError(f"place got {len(layouts)} layouts for {len(index)} worlds")
        for i, layout in zip(index, layouts):
            self.layouts[i] = layout
            self.missions[i] = layout.mission
            self.static[i] = 0
            for obj, x, y in layout.objects:
                self.static[i, y, x, self.game.objects.index(obj)] = 1
            self.agent[i] = layout.agent
            self.waypoints[i] = 0
            self.n_waypoints[i] = len(layout.waypoints)
            if layout.waypoints:
                self.waypoints[i, : len(layout.waypoints)] = layout.waypoints
            self.progress[i] = 0
            self.region[i] = layout.region
            self.steps[i] = 0
        if self._background is not None and len(index):
            self._background[index] = render_static(self.static[index], self.game.objects, scale=self.image_scale)

    # -- snapshots -----------------------------------------------------------------
    STATE_ARRAYS = ("static", "agent", "waypoints", "n_waypoints", "progress", "region", "steps")

    def state_dict(self) -> dict:
        """Everything that changes as the worlds run (the arrays, the layouts and missions,
        each world's generator state), as numpy arrays and plain values (a checkpoint turns
        the arrays into tensors: ``visgail.learn.checkpoint.arrays_to_tensors``): a run whose
        episodes go on across iterations restores its worlds exactly with ``load_state_dict``."""
        return {
            "game": self.game.number,
            "num_worlds": self.num_worlds,
            **{name: getattr(self, name).copy() for name in self.STATE_ARRAYS},
            "missions": list(self.missions),
            "layouts": [None if lay is None else _layout_to_dict(lay) for lay in self.layouts],
            "rngs": [rng.bit_generator.state for rng in self.rngs],
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore what ``state_dict`` saved; ``ValueError`` if it is another game or size."""
        if state.get("game") != self.game.number or state.get("num_worlds") != self.num_worlds:
            raise ValueError(
                f"world state is of game {state.get('game')} x {state.get('num_worlds')}, "
                f"not game {self.game.number} x {self.num_worlds}"
            )
        for name in self.STATE_ARRAYS:
            want = getattr(self, name)
            value = np.asarray(state[name], dtype=want.dtype)
            if value.shape != want.shape:
                raise ValueError(f"world state {name} has shape {value.shape}, expected {want.shape}")
            setattr(self, name, value.copy())
        self.missions = list(state["missions"])
        self.layouts = [None if d is None else _layout_from_dict(d) for d in state["layouts"]]
        rngs = []
        for s in state["rngs"]:
            rng = np.random.Generator(getattr(np.random, s["bit_generator"])())
            rng.bit_generator.state = s
            rngs.append(rng)
        self.rngs = rngs
        self._background = None  # re-rendered from ``static`` on the next frame

    # -- dynamics ------------------------------------------------------------------
    def move(self, actions: np.ndarray) -> np.ndarray:
        """Apply one validated action per world; returns ``(B,)`` bool success.

        ``actions`` is ``(B,)`` int in ``0..3`` (discrete) or ``(B, 2)`` float in
        ``[-1, 1]`` (continuous)."""
        if self.continuous:
            self.agent = np.clip(self.agent + actions, 0.0, GRID_SIZE - 1)
        else:
            self.agent = np.clip(self.agent + ACTION_DELTAS[actions], 0, GRID_SIZE - 1).astype(np.float64)
        self.steps += 1
        cells = cell_of(self.agent)
        rows = np.arange(self.num_worlds)
        pending = self.progress < self.n_waypoints
        nxt = self.waypoints[rows, np.minimum(self.progress, self.waypoints.shape[1] - 1)]
        self.progress += pending & (nxt == cells).all(axis=1)
        return (self.progress == self.n_waypoints) & self.region[rows, cells[:, 1], cells[:, 0]]

    # -- observations --------------------------------------------------------------
    def manyhot(self) -> np.ndarray:
        """``(B, H, W, O)`` uint8 many-hot state, the agent in channel 0."""
        state = self.static.copy()
        cells = cell_of(self.agent)
        state[np.arange(self.num_worlds), cells[:, 1], cells[:, 0], 0] = 1
        return state

    def images(self, index: np.ndarray | None = None) -> np.ndarray:
        """``(B, S, S, 3)`` uint8 frames (a new array), the agent drawn at its real
        position; with ``index``, only those worlds' frames. The static part of each
        frame is rendered once per layout and kept."""
        if self._background is None:
            self._background = render_static(self.static, self.game.objects, scale=self.image_scale)
        if index is None:
            frames, agents = self._background.copy(), self.agent
        else:
            frames, agents = self._background[index], self.agent[index]
        draw_agents(frames, agents, scale=self.image_scale)
        return frames

    # -- targets (for the expert) --------------------------------------------------
    def current_targets(self) -> np.ndarray:
        """``(B, 2)`` float: the next waypoint, or once all are visited the region cell
        nearest the agent (Manhattan when discrete, Euclidean when continuous; ties go
        to the first cell in row-major order)."""
        rows = np.arange(self.num_worlds)
        ys, xs = np.mgrid[0:GRID_SIZE, 0:GRID_SIZE]
        cells = np.stack([xs.ravel(), ys.ravel()], axis=1).astype(np.float64)  # (H*W, 2)
        diff = cells[None] - self.agent[:, None]
        dist = np.abs(diff).sum(-1) if not self.continuous else np.sqrt((diff**2).sum(-1))
        dist = np.where(self.region.reshape(self.num_worlds, -1), dist, np.inf)
        nearest = cells[np.argmin(dist, axis=1)]
        pending = self.progress < self.n_waypoints
        nxt = self.waypoints[rows, np.minimum(self.progress, self.waypoints.shape[1] - 1)].astype(np.float64)
        return np.where(pending[:, None], nxt, nearest)


def _layout_to_dict(layout: Layout) -> dict:
    return {
        "objects": [(obj.name, int(x), int(y)) for obj, x, y in layout.objects],
        "agent": [int(v) for v in layout.agent],
        "waypoints": [[int(v) for v in wp] for wp in layout.waypoints],
        "region": np.asarray(layout.region, dtype=bool).copy(),
        "mission": layout.mission,
    }


def _layout_from_dict(d: dict) -> Layout:
    return Layout(
        objects=tuple((Obj[name], x, y) for name, x, y in d["objects"]),
        agent=tuple(d["agent"]),
        waypoints=tuple(tuple(wp) for wp in d["waypoints"]),
        region=np.asarray(d["region"], dtype=bool).copy(),
        mission=d["mission"],
    )
