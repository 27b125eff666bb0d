"""Record one episode, and step through it in an ipywidgets viewer.

``record_rollout(env, policy, seed=...)`` plays one episode of a ``MazeEnv`` made with
``render_mode="rgb_array"`` (its ``render_scale`` sets the frame size) and keeps every
frame, action and agent position. ``RolloutViewer`` (or ``rollout_viewer(rollout)``)
shows it: a ``Play`` button and an ``IntSlider`` over the steps, the frame as PNG bytes
in an ``Image`` of fixed width, and a ``Label`` with the step, the action taken there
and the mission.

The ``Play``/``IntSlider`` pair is joined twice: by ``widgets.jslink`` so playback runs
in the browser without a round trip, and by ``widgets.link`` in the kernel so that
setting either value from Python (a test, no browser) moves the other. A Python
observer on the slider redraws the image and label, synchronously, so headless code
can set ``viewer.slider.value = k`` and read ``viewer.image.value`` at once.

Nothing here displays anything: the viewer is a ``VBox``; a notebook shows it by making
it a cell's last expression.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import ipywidgets as widgets
import numpy as np
from PIL import Image as PILImage

from visgail.env.expert import find_world
from visgail.plots.frames import format_action


@dataclass(frozen=True)
class Rollout:
    """One recorded episode of ``T`` steps."""

    frames: np.ndarray
    """``(T + 1, S, S, 3)`` uint8: the states ``s_0 .. s_T`` as rendered."""
    actions: np.ndarray
    """``(T, 2)`` float32 (continuous, clipped to ``[-1, 1]``) or ``(T,)`` int64; ``a_t``
    is taken in ``s_t``."""
    positions: np.ndarray
    """``(T + 1, 2)`` float64 agent positions ``(x, y)`` in world units (``y`` down)."""
    mission: str
    """The episode's mission text."""
    success: bool
    """Whether the episode ended on the goal (else it hit the cap or ``max_steps``)."""


def record_rollout(env: Any, policy: Callable[[Any], Any], *, seed: int, max_steps: int | None = None) -> Rollout:
    """Play one episode of ``env`` from ``reset(seed=seed)``.

    ``policy`` is called with the env (the ``visgail.Expert`` convention) and returns
    one action; continuous actions are clipped to ``[-1, 1]^2`` before stepping. The
    episode stops on success, on the env's cap, or after ``max_steps`` actions.
    """
    if getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError(f"env must be made with render_mode='rgb_array', got {getattr(env, 'render_mode', None)!r}")
    if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1):
        raise ValueError(f"max_steps must be a positive integer or None, got {max_steps!r}")
    _, info = env.reset(seed=seed)
    world = find_world(env)
    frames, positions, actions = [env.render()], [world.agent[0].copy()], []
    success = False
    while max_steps is None or len(actions) < max_steps:
        action = policy(env)
        if world.continuous:
            action = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        else:
            action = int(action)
        _, _, terminated, truncated, _ = env.step(action)
        actions.append(action)
        frames.append(env.render())
        positions.append(world.agent[0].copy())
        success = bool(terminated)
        if terminated or truncated:
            break
    dtype = np.float32 if world.continuous else np.int64
    shape = (0, 2) if world.continuous else (0,)
    acts = np.asarray(actions, dtype=dtype) if actions else np.zeros(shape, dtype=dtype)
    return Rollout(np.stack(frames), acts, np.stack(positions), str(info["mission"]), success)


def png_bytes(frame: np.ndarray) -> bytes:
    """``(S, S, 3)`` uint8 frame -> PNG file bytes (no metadata, so deterministic)."""
    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise ValueError(f"frame must be (S, S, 3) uint8, got {frame.shape} {frame.dtype}")
    buf = io.BytesIO()
    PILImage.fromarray(frame).save(buf, format="PNG")
    return buf.getvalue()


class RolloutViewer(widgets.VBox):
    """Step through ``frames`` (``(T + 1, S, S, 3)`` uint8) with their ``actions``
    (``T`` of them, ``a_t`` taken in frame ``t``) and the episode's ``mission``.

    Attributes ``play``, ``slider``, ``image`` and ``label`` are the widgets;
    ``step`` is the frame shown. ``success`` (if known) is named in the last caption.
    """

    def __init__(
        self,
        frames: np.ndarray,
        actions: np.ndarray,
        mission: str,
        *,
        success: bool | None = None,
        width: int = 320,
        interval_ms: int = 400,
    ) -> None:
        frames = np.asarray(frames)
        if frames.ndim != 4 or len(frames) != len(actions) + 1:
            raise ValueError(
                f"frames must be (T + 1, S, S, 3) for T = len(actions) = {len(actions)}, got {frames.shape}"
            )
        if isinstance(width, bool) or not isinstance(width, int) or width < 1:
            raise ValueError(f"width must be a positive integer (pixels), got {width!r}")
        self.frames, self.actions, self.mission, self.success = frames, actions, mission, success
        self._png: dict[int, bytes] = {}
        last = len(frames) - 1
        self.play = widgets.Play(value=0, min=0, max=last, step=1, interval=interval_ms, description="Play")
        self.slider = widgets.IntSlider(value=0, min=0, max=last, step=1, description="Step")
        self._links = (
            widgets.jslink((self.play, "value"), (self.slider, "value")),
            widgets.link((self.play, "value"), (self.slider, "value")),
        )
        self.image = widgets.Image(value=self.png(0), format="png", width=width, height=width)
        self.label = widgets.Label(value=self.caption(0))
        self.slider.observe(self._on_step, names="value")
        super().__init__([widgets.HBox([self.play, self.slider]), self.image, self.label])

    @property
    def step(self) -> int:
        """The frame index shown now."""
        return int(self.slider.value)

    def png(self, t: int) -> bytes:
        """PNG bytes of frame ``t`` (encoded once, then cached)."""
        if t not in self._png:
            self._png[t] = png_bytes(self.frames[t])
        return self._png[t]

    def caption(self, t: int) -> str:
        """``"Step t/T | action ... | mission"``; the last frame names the outcome."""
        last = len(self.frames) - 1
        if t < last:
            what = f"action {format_action(self.actions[t])}"
        else:
            what = {True: "goal reached", False: "episode cut off", None: "episode over"}[self.success]
        return f"Step {t}/{last} | {what} | {self.mission}"

    def _on_step(self, change: dict[str, Any]) -> None:
        t = int(change["new"])
        self.image.value = self.png(t)
        self.label.value = self.caption(t)


def rollout_viewer(rollout: Rollout, **kwargs: Any) -> RolloutViewer:
    """A ``RolloutViewer`` of a recorded ``Rollout`` (keyword options pass through)."""
    return RolloutViewer(rollout.frames, rollout.actions, rollout.mission, success=rollout.success, **kwargs)
