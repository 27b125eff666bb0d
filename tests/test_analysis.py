import numpy as np

from visgail.studies.action_field import action_field, layout_with_agent_everywhere


def toward_goal(obs):
    """A policy that reads the many-hot state: unit step from the agent to Goal0."""
    agent = np.argwhere(obs[..., 0])[:, [2, 1]]  # (x, y) per observation, in order
    goal = np.argwhere(obs[..., 1])[:, [2, 1]]
    d = (goal - agent).astype(float)
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1.0)


def test_field_covers_every_cell_once_and_reads_the_policy():
    field = action_field(toward_goal, 1, obs_type="manyhot", continuous=True, seed=0)
    assert field.goal == (5, 5)
    assert len({tuple(c) for c in field.cells}) == 100
    d = np.array(field.goal) - field.cells
    off = (d != 0).any(1)
    cos = (field.actions[off] * d[off]).sum(1) / np.linalg.norm(d[off], axis=1)
    assert np.allclose(cos, 1.0)


def test_images_show_the_agent_in_each_cell():
    world, obs = layout_with_agent_everywhere(1, obs_type="image", continuous=False, seed=3)
    assert obs.shape == (100, 53, 53, 3)
    assert len({o.tobytes() for o in obs}) == 100
    assert all(layout.objects == world.layouts[0].objects for layout in world.layouts)
