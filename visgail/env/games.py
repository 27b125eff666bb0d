"""The paper's 11 games (Section 3.1) as random 10x10 layouts.

Every game is one small class that says only what differs: the object types it uses
(its many-hot channels), how its layout is drawn, its mission text and its target. A
target is the same for all games: an ordered list of *waypoints* (cells to pass through
first, possibly none) and a final *region* (the cells that end the episode with
success once every waypoint has been visited). The expert (``visgail.env.expert``) heads to
the next waypoint, then to the nearest cell of the region.

Coordinates follow ``visgail.env.constants``: ``(x, y)``, ``y`` grows downwards.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visgail.env.constants import GRID_SIZE, Obj

Cell = tuple[int, int]
CORNERS: dict[str, Cell] = {
    "Top-Left": (0, 0),
    "Top-Right": (GRID_SIZE - 1, 0),
    "Bottom-Left": (0, GRID_SIZE - 1),
    "Bottom-Right": (GRID_SIZE - 1, GRID_SIZE - 1),
}


@dataclass(frozen=True)
class Layout:
    """One sampled world.

    Attributes:
        objects: the static objects, ``(type, x, y)`` each; the agent is not among them.
        agent: the agent's start cell ``(x, y)``.
        waypoints: cells to visit in this order before the region counts.
        region: ``(H, W)`` bool, ``region[y, x]`` is True where the final goal is met.
        mission: the mission text, in the paper's form.
    """

    objects: tuple[tuple[Obj, int, int], ...]
    agent: Cell
    waypoints: tuple[Cell, ...]
    region: np.ndarray
    mission: str

    def optimal_moves(self) -> int:
        """Fewest discrete moves that solve this layout: the Manhattan distance from the
        start through every waypoint, then to the nearest region cell."""
        total, here = 0, self.agent
        for wp in self.waypoints:
            total += abs(wp[0] - here[0]) + abs(wp[1] - here[1])
            here = wp
        ys, xs = np.nonzero(self.region)
        return total + int(np.min(np.abs(xs - here[0]) + np.abs(ys - here[1])))


class _Placer:
    """Draws distinct cells of the grid."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng
        self.used: set[Cell] = set()

    def take(self, cell: Cell) -> Cell:
        if cell in self.used:
            raise ValueError(f"cell {cell} is needed twice in this layout (is goal_pos on a target?)")
        self.used.add(cell)
        return cell

    def free(self) -> Cell:
        while True:
            cell = (int(self.rng.integers(GRID_SIZE)), int(self.rng.integers(GRID_SIZE)))
            if cell not in self.used:
                return self.take(cell)


def _cell_mask(cells: list[Cell] | tuple[Cell, ...]) -> np.ndarray:
    mask = np.zeros((GRID_SIZE, GRID_SIZE), dtype=bool)
    for x, y in cells:
        mask[y, x] = True
    return mask


def _inside(cell: Cell) -> bool:
    return 0 <= cell[0] < GRID_SIZE and 0 <= cell[1] < GRID_SIZE


class Game:
    """Base class: subclasses set the class attributes and implement ``_layout``."""

    number: int
    name: str
    title: str
    objects: tuple[Obj, ...]
    """Many-hot channels, in order; ``Obj.AGENT`` is always channel 0."""
    max_waypoints: int = 0
    has_goal0: bool = True
    """Whether the layout options ``goal_pos`` and ``spawn_radius`` (around Goal0) apply."""

    def _layout(
        self, rng: np.random.Generator, place: _Placer, goal0: Cell | None
    ) -> tuple[list[tuple[Obj, int, int]], list[Cell], np.ndarray, str]:
        raise NotImplementedError

    def sample(
        self,
        rng: np.random.Generator,
        *,
        goal_pos: Cell | None = None,
        spawn_radius: float | None = None,
    ) -> Layout:
        """Draw a layout. ``goal_pos`` fixes Goal0's cell; ``spawn_radius`` keeps the
        agent's start within that Euclidean distance of Goal0 (Section 4.2)."""
        place = _Placer(rng)
        goal0 = place.take(goal_pos) if goal_pos is not None else None
        objects, waypoints, region, mission = self._layout(rng, place, goal0)
        centre = next(((x, y) for o, x, y in objects if o is Obj.GOAL0), None)
        blocked = set(place.used) | set(waypoints)
        candidates = [
            (x, y)
            for y in range(GRID_SIZE)
            for x in range(GRID_SIZE)
            if (x, y) not in blocked
            and not region[y, x]
            and (spawn_radius is None or (x - centre[0]) ** 2 + (y - centre[1]) ** 2 <= spawn_radius**2)
        ]
        if not candidates:
            raise ValueError(f"no free start cell for {self.title} with spawn_radius={spawn_radius}")
        agent = candidates[int(rng.integers(len(candidates)))]
        return Layout(tuple(objects), agent, tuple(waypoints), region, mission)


def _goal0(place: _Placer, goal0: Cell | None) -> Cell:
    return goal0 if goal0 is not None else place.free()


class NavigateToObject(Game):
    number, name, title = 1, "NavigateToObject", "Navigate to Object"
    objects = (Obj.AGENT, Obj.GOAL0, Obj.GOAL1)  # Goal1 is a distractor: 10x10x3 (Sec. 4.1)

    def _layout(self, rng, place, goal0):
        g0, g1 = _goal0(place, goal0), place.free()
        objs = [(Obj.GOAL0, *g0), (Obj.GOAL1, *g1)]
        return objs, [], _cell_mask([g0]), "Go to Goal0"


class OrderedSequence(Game):
    number, name, title = 2, "OrderedSequence", "Navigate to Ordered Sequence of Objects"
    objects = (Obj.AGENT, Obj.GOAL0, Obj.GOAL1, Obj.GOAL2)
    max_waypoints = 2

    def _layout(self, rng, place, goal0):
        cells = [_goal0(place, goal0), place.free(), place.free()]
        order = [int(i) for i in rng.permutation(3)]
        objs = [(Obj.GOAL0 + i, *cells[i]) for i in range(3)]
        mission = "Go to Goal{}, then Goal{}, then Goal{}".format(*order)
        waypoints = [cells[order[0]], cells[order[1]]]
        return [(Obj(o), x, y) for o, x, y in objs], waypoints, _cell_mask([cells[order[2]]]), mission


class ConditionalGoal(Game):
    number, name, title = 3, "ConditionalGoal", "Navigate to Conditional Goal"
    objects = (Obj.AGENT, Obj.GOAL0, Obj.GOAL1, Obj.INDICATOR_RED, Obj.INDICATOR_GREEN)

    def _layout(self, rng, place, goal0):
        g0, g1, ind = _goal0(place, goal0), place.free(), place.free()
        red = bool(rng.integers(2))
        objs = [(Obj.GOAL0, *g0), (Obj.GOAL1, *g1)]
        objs.append((Obj.INDICATOR_RED if red else Obj.INDICATOR_GREEN, *ind))
        mission = "If the indicator is red, go to Goal0, otherwise Goal1"
        return objs, [], _cell_mask([g0 if red else g1]), mission


class ConditionalRules(Game):
    """Red indicator: reach Goal0 by the long route, defined as passing first through the
    grid corner farthest (Manhattan) from Goal0; otherwise reach Goal0 by any route."""

    number, name, title = 4, "ConditionalRules", "Navigate with Conditional Rules"
    objects = (Obj.AGENT, Obj.GOAL0, Obj.INDICATOR_RED, Obj.INDICATOR_GREEN)
    max_waypoints = 1

    def _layout(self, rng, place, goal0):
        g0 = _goal0(place, goal0)
        red = bool(rng.integers(2))
        far = max(CORNERS.values(), key=lambda c: abs(c[0] - g0[0]) + abs(c[1] - g0[1]))
        if red:
            place.take(far)
        ind = place.free()
        objs = [(Obj.GOAL0, *g0), (Obj.INDICATOR_RED if red else Obj.INDICATOR_GREEN, *ind)]
        mission = "If the indicator is red, go to Goal0 via the longest path, otherwise via the shortest path"
        return objs, [far] if red else [], _cell_mask([g0]), mission


_SIDES: dict[str, Cell] = {"left of": (-1, 0), "right of": (1, 0), "above": (0, -1), "below": (0, 1)}


class AdjacentLocation(Game):
    number, name, title = 5, "AdjacentLocation", "Navigate to Adjacent Location"
    objects = (Obj.AGENT, Obj.GOAL0)

    def _layout(self, rng, place, goal0):
        g0 = _goal0(place, goal0)
        sides = [s for s, (dx, dy) in _SIDES.items() if _inside((g0[0] + dx, g0[1] + dy))]
        side = sides[int(rng.integers(len(sides)))]
        dx, dy = _SIDES[side]
        target = place.take((g0[0] + dx, g0[1] + dy))
        return [(Obj.GOAL0, *g0)], [], _cell_mask([target]), side_mission(side)


def side_mission(side: str) -> str:
    """Game 5's mission for the tile ``side`` of Goal0 (``"left of"``, ``"right of"``,
    ``"above"`` or ``"below"``)."""
    return f"Go to the tile {side} Goal0"


def _tiles(n: int, direction: str) -> str:
    return f"{n} tile{'s' if n != 1 else ''} {direction}"


def offset_mission(dx: int, dy: int) -> str:
    """Game 6's mission for the target ``(dx, dy)`` cells from Goal0 (``x`` right, ``y`` down)."""
    horiz = _tiles(abs(dx), "left" if dx < 0 else "right")
    vert = _tiles(abs(dy), "up" if dy < 0 else "down")
    return f"Go to {horiz}, {vert} from Goal0"


class RelativeLocation(Game):
    """Offsets of 1 to 3 tiles on each axis, redrawn until the target is inside the grid."""

    number, name, title = 6, "RelativeLocation", "Navigate to Relative Location"
    objects = (Obj.AGENT, Obj.GOAL0)

    def _layout(self, rng, place, goal0):
        g0 = _goal0(place, goal0)
        while True:
            dx = int(rng.integers(1, 4)) * (1 if rng.integers(2) else -1)
            dy = int(rng.integers(1, 4)) * (1 if rng.integers(2) else -1)
            if _inside((g0[0] + dx, g0[1] + dy)):
                break
        target = place.take((g0[0] + dx, g0[1] + dy))
        return [(Obj.GOAL0, *g0)], [], _cell_mask([target]), offset_mission(dx, dy)


class AbsoluteCorner(Game):
    number, name, title = 7, "AbsoluteCorner", "Navigate to Absolute Location (a)"
    objects = (Obj.AGENT, Obj.GOAL0, Obj.GOAL1)  # both goals are distractors

    def _layout(self, rng, place, goal0):
        names = list(CORNERS)
        corner = names[int(rng.integers(len(names)))]
        target = place.take(CORNERS[corner])
        g0, g1 = _goal0(place, goal0), place.free()
        return [(Obj.GOAL0, *g0), (Obj.GOAL1, *g1)], [], _cell_mask([target]), corner_mission(corner)


def corner_mission(corner: str) -> str:
    """Game 7's mission for ``corner``, a key of ``CORNERS``."""
    return f"Go to {corner}"


def cell_mission(x: int, y: int) -> str:
    """Game 8's mission for the target cell ``(x, y)`` (``x`` right, ``y`` down)."""
    return f"Go to {x},{y}"


class AbsoluteCell(Game):
    number, name, title = 8, "AbsoluteCell", "Navigate to Absolute Location (b)"
    objects = (Obj.AGENT, Obj.GOAL0, Obj.GOAL1)  # both goals are distractors

    def _layout(self, rng, place, goal0):
        g0 = _goal0(place, goal0)
        target, g1 = place.free(), place.free()
        objs = [(Obj.GOAL0, *g0), (Obj.GOAL1, *g1)]
        return objs, [], _cell_mask([target]), cell_mission(*target)


class SpecificTileType(Game):
    """Four Water and four Grass tiles; the mission names one type, any tile of it counts."""

    number, name, title = 9, "SpecificTileType", "Navigate to Specific Tile Type"
    objects = (Obj.AGENT, Obj.WATER, Obj.GRASS)
    has_goal0 = False
    n_tiles = 4

    def _layout(self, rng, place, goal0):
        water = [place.free() for _ in range(self.n_tiles)]
        grass = [place.free() for _ in range(self.n_tiles)]
        objs = [(Obj.WATER, *c) for c in water] + [(Obj.GRASS, *c) for c in grass]
        kind = "Water" if rng.integers(2) else "Grass"
        return objs, [], _cell_mask(water if kind == "Water" else grass), f"Go to a {kind} tile"


class CalculatedLocation(Game):
    """Goal0 and Goal1 are drawn with even offsets on both axes, at least 2 apart, so the
    midpoint is a cell of its own."""

    number, name, title = 10, "CalculatedLocation", "Navigate to Calculated Location"
    objects = (Obj.AGENT, Obj.GOAL0, Obj.GOAL1)

    def _layout(self, rng, place, goal0):
        g0 = _goal0(place, goal0)
        while True:
            g1 = (int(rng.integers(GRID_SIZE)), int(rng.integers(GRID_SIZE)))
            dx, dy = g1[0] - g0[0], g1[1] - g0[1]
            if dx % 2 == 0 and dy % 2 == 0 and (dx, dy) != (0, 0) and g1 not in place.used:
                break
        place.take(g1)
        mid = place.take((g0[0] + dx // 2, g0[1] + dy // 2))
        objs = [(Obj.GOAL0, *g0), (Obj.GOAL1, *g1)]
        return objs, [], _cell_mask([mid]), "Go to midway between Goal0 and Goal1"


class AbstractLocation(Game):
    number, name, title = 11, "AbstractLocation", "Navigate to Abstract Location"
    objects = (Obj.AGENT, Obj.GOAL0, Obj.GOAL1)  # both goals are distractors

    def _layout(self, rng, place, goal0):
        half = ("north", "south", "east", "west")[int(rng.integers(4))]
        region = np.zeros((GRID_SIZE, GRID_SIZE), dtype=bool)
        h = GRID_SIZE // 2
        {"north": region[:h], "south": region[h:], "west": region[:, :h], "east": region[:, h:]}[half][...] = True
        g0, g1 = _goal0(place, goal0), place.free()
        return [(Obj.GOAL0, *g0), (Obj.GOAL1, *g1)], [], region, half_mission(half)


def half_mission(half: str) -> str:
    """Game 11's mission for the ``half`` of the grid (north, south, east or west)."""
    return f"Go to the {half} half"


GAME_CLASSES: dict[int, type[Game]] = {
    cls.number: cls
    for cls in (
        NavigateToObject,
        OrderedSequence,
        ConditionalGoal,
        ConditionalRules,
        AdjacentLocation,
        RelativeLocation,
        AbsoluteCorner,
        AbsoluteCell,
        SpecificTileType,
        CalculatedLocation,
        AbstractLocation,
    )
}


def get_game(game: int) -> Game:
    """The game with the paper's number ``game`` (1 to 11)."""
    if isinstance(game, bool) or not isinstance(game, (int, np.integer)) or int(game) not in GAME_CLASSES:
        raise ValueError(f"unknown game {game!r}: choose one of {sorted(GAME_CLASSES)}")
    return GAME_CLASSES[int(game)]()
