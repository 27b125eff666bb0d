"""The rollout recorder and the step-through viewer, driven headlessly: widget
observers run synchronously in the kernel, so setting ``slider.value`` must change the
image bytes and the label at once (RECIPES: ipywidgets step-through viewer)."""

from __future__ import annotations

import io

import gymnasium as gym
import ipywidgets as widgets
import numpy as np
import pytest
from ipywidgets.widgets.widget_link import Link
from PIL import Image

import visgail
from visgail.env.constants import COLOURS, IMAGE_SIZE, Obj
from visgail.env.world import cell_of
from visgail.plots.frames import format_action, to_pixels
from visgail.plots.widgets import RolloutViewer, png_bytes, record_rollout, rollout_viewer

SCALE = 2


def render_env(game=1, action_type="continuous", **kw):
    return gym.make(visgail.GAMES[game], action_type=action_type, render_mode="rgb_array", render_scale=SCALE, **kw)


@pytest.fixture(scope="module")
def rollout():
    env = render_env(2)
    return record_rollout(env, visgail.Expert(noise_std=0.0, seed=0), seed=3)


def decode(png: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def agent_centroid(frame: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero((frame == COLOURS[Obj.AGENT]).all(axis=-1))
    return np.array([xs.mean(), ys.mean()])


def test_record_rollout_shapes_and_success(rollout):
    t = len(rollout.actions)
    size = IMAGE_SIZE * SCALE
    assert t >= 3, "Game 2 visits three goals: the episode cannot be this short"
    assert rollout.frames.shape == (t + 1, size, size, 3) and rollout.frames.dtype == np.uint8
    assert rollout.actions.shape == (t, 2) and rollout.actions.dtype == np.float32
    assert np.abs(rollout.actions).max() <= 1.0
    assert rollout.positions.shape == (t + 1, 2)
    assert rollout.success
    assert rollout.mission.startswith("Go to Goal")
    # positions follow the actions: x_{t+1} = clip(x_t + a_t)
    np.testing.assert_allclose(np.diff(rollout.positions, axis=0), rollout.actions, atol=1e-6)


def test_frames_show_the_agent_where_the_positions_say(rollout):
    for frame, pos in zip(rollout.frames, rollout.positions):
        np.testing.assert_allclose(agent_centroid(frame), to_pixels(pos, frame.shape[0]), atol=1.0)


def test_rollout_ends_in_the_goal_region(rollout):
    env = render_env(2)
    env.reset(seed=3)
    region = env.unwrapped.world.region[0]
    x, y = cell_of(rollout.positions[-1:])[0]
    assert region[y, x]
    x0, y0 = cell_of(rollout.positions[:1])[0]
    assert not region[y0, x0]


def test_record_rollout_stops_at_max_steps():
    still = record_rollout(render_env(1), lambda env: np.zeros(2), seed=0, max_steps=5)
    assert len(still.actions) == 5 and len(still.frames) == 6 and not still.success
    np.testing.assert_array_equal(still.frames[0], still.frames[-1])


def test_record_rollout_clips_continuous_actions():
    r = record_rollout(render_env(1), lambda env: np.array([5.0, -5.0]), seed=0, max_steps=2)
    np.testing.assert_array_equal(r.actions, [[1.0, -1.0], [1.0, -1.0]])


def test_record_rollout_needs_rgb_array_render_mode():
    env = gym.make(visgail.GAMES[1])
    with pytest.raises(ValueError, match="render_mode"):
        record_rollout(env, visgail.Expert(0.0), seed=0)


def test_slider_changes_image_and_label(rollout):
    viewer = rollout_viewer(rollout)
    last = len(rollout.frames) - 1
    assert viewer.step == 0 and viewer.slider.max == last and viewer.play.max == last
    np.testing.assert_array_equal(decode(viewer.image.value), rollout.frames[0])
    first_png = viewer.image.value
    viewer.slider.value = 2
    assert viewer.image.value != first_png
    np.testing.assert_array_equal(decode(viewer.image.value), rollout.frames[2])
    assert viewer.label.value == f"Step 2/{last} | action {format_action(rollout.actions[2])} | {rollout.mission}"
    viewer.slider.value = last
    np.testing.assert_array_equal(decode(viewer.image.value), rollout.frames[last])
    assert viewer.label.value.startswith(f"Step {last}/{last} | goal reached")
    viewer.slider.value = 0
    assert viewer.image.value == first_png


def test_play_drives_the_slider_in_the_kernel(rollout):
    viewer = rollout_viewer(rollout)
    viewer.play.value = 3
    assert viewer.slider.value == 3 and viewer.label.value.startswith("Step 3/")
    viewer.slider.value = 1
    assert viewer.play.value == 1
    js = [link for link in viewer._links if isinstance(link, Link)]
    assert js and js[0].source == (viewer.play, "value") and js[0].target == (viewer.slider, "value")


def test_viewer_layout_and_fixed_width(rollout):
    viewer = RolloutViewer(rollout.frames, rollout.actions, "a mission", width=300)
    assert isinstance(viewer, widgets.VBox)
    assert viewer.image.width == "300" and viewer.image.format == "png"
    assert viewer.children[1] is viewer.image and viewer.children[2] is viewer.label
    assert viewer.label.value.endswith("| a mission")


def test_discrete_rollout_names_its_actions():
    r = record_rollout(render_env(1, "discrete"), visgail.Expert(0.0), seed=0)
    assert r.actions.dtype == np.int64 and r.success
    viewer = rollout_viewer(r)
    assert visgail.Action(int(r.actions[0])).name in viewer.label.value


def test_viewer_refuses_mismatched_lengths(rollout):
    with pytest.raises(ValueError, match="len\\(actions\\)"):
        RolloutViewer(rollout.frames[:-1], rollout.actions, "m")
    with pytest.raises(ValueError, match="width"):
        RolloutViewer(rollout.frames, rollout.actions, "m", width=0)


def test_png_bytes_round_trip_and_determinism(rollout):
    frame = rollout.frames[0]
    assert png_bytes(frame) == png_bytes(frame.copy())
    np.testing.assert_array_equal(decode(png_bytes(frame)), frame)
    with pytest.raises(ValueError, match="uint8"):
        png_bytes(frame.astype(np.float32))
