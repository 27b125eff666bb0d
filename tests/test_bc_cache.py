"""visgail.studies.bc_cache: a cached BC training loads the weights the training makes, bit
for bit; any change of its inputs is another key; a damaged or foreign file is trained
again and overwritten; and notebook 07's runs from one BC start share it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from visgail.env.datasets import generate_dataset
from visgail.learn.bc import BCConfig
from visgail.learn.gail_config import GAILConfig, build_policy
from visgail.studies.bc_cache import KIND, bc_key, cached_train_bc

pytestmark = pytest.mark.usefixtures("one_thread")

CONFIG = GAILConfig(obs_type="manyhot", action_type="discrete", manyhot_layers=0)
BC = BCConfig(epochs=2, batch_size=32, lr=1e-3, lr_decay=1.0)


@pytest.fixture(scope="module")
def demos():
    return generate_dataset(1, 6, obs_type="manyhot", action_type="discrete", seed=3, progress=False)


def fresh(seed: int = 0) -> torch.nn.Module:
    torch.manual_seed(seed)
    return build_policy(CONFIG, (10, 10, 3))


def weights(policy: torch.nn.Module) -> dict[str, np.ndarray]:
    return {k: v.numpy().copy() for k, v in policy.state_dict().items()}


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


def test_a_loaded_policy_holds_the_trained_weights_bit_for_bit(demos, tmp_path):
    plain = fresh()
    assert cached_train_bc(plain, demos, BC, seed=1, cache_dir=None) is False
    assert list(tmp_path.iterdir()) == []
    stored, loaded = fresh(), fresh()
    assert cached_train_bc(stored, demos, BC, seed=1, cache_dir=tmp_path) is False  # trained, then kept
    assert [p.name for p in tmp_path.iterdir()] == [f"{KIND}-{bc_key(fresh(), demos, BC, 1)}.pt"]
    assert cached_train_bc(loaded, demos, BC, seed=1, cache_dir=tmp_path) is True  # read back
    assert same(weights(plain), weights(stored)) and same(weights(plain), weights(loaded))
    assert not same(weights(plain), weights(fresh()))  # training moved the weights


def test_every_input_of_the_training_is_in_the_key(demos):
    key = bc_key(fresh(), demos, BC, 1)
    assert key == bc_key(fresh(), demos, BC, 1)
    other_demos = dataclasses.replace(demos, actions=(demos.actions + 1) % 4)
    variants = [
        bc_key(fresh(seed=5), demos, BC, 1),  # other initial weights
        bc_key(build_policy(dataclasses.replace(CONFIG, manyhot_layers=1), (10, 10, 3)), demos, BC, 1),
        bc_key(fresh(), other_demos, BC, 1),
        bc_key(fresh(), demos, dataclasses.replace(BC, epochs=3), 1),
        bc_key(fresh(), demos, BC, 2),
    ]
    assert len({key, *variants}) == 1 + len(variants)


@pytest.mark.parametrize("content", [b"", b"not a checkpoint", None])
def test_a_damaged_or_foreign_file_is_trained_again_and_overwritten(content, demos, tmp_path):
    from visgail.learn.checkpoint import save_checkpoint

    path = tmp_path / f"{KIND}-{bc_key(fresh(), demos, BC, 1)}.pt"
    if content is None:  # ours in form, but another policy's weights under this name
        save_checkpoint(path, kind=KIND, state={"key": "0" * 24, "policy": fresh(seed=9).state_dict()})
    else:
        path.write_bytes(content)
    policy = fresh()
    assert cached_train_bc(policy, demos, BC, seed=1, cache_dir=tmp_path) is False
    reference = fresh()
    cached_train_bc(reference, demos, BC, seed=1, cache_dir=None)
    assert same(weights(policy), weights(reference))
    again = fresh()
    assert cached_train_bc(again, demos, BC, seed=1, cache_dir=tmp_path) is True
    assert same(weights(again), weights(reference))


def test_runs_of_two_variants_share_one_bc_start(tmp_path):
    from visgail.studies.adversarial import run_adversarial

    bc_dir = tmp_path / "bc"
    a = run_adversarial("airl", 0, budget="quick", data_dir=str(tmp_path), bc_dir=bc_dir)
    assert len(list(bc_dir.iterdir())) == 1
    b = run_adversarial("log_d", 0, budget="quick", data_dir=str(tmp_path), bc_dir=bc_dir)
    assert len(list(bc_dir.iterdir())) == 1  # the second run loaded the first one's
    plain = run_adversarial("log_d", 0, budget="quick", data_dir=str(tmp_path))
    assert a["bc_start"] == b["bc_start"]
    drop = lambda d: {k: v for k, v in d.items() if k != "cpu_s"}  # noqa: E731 (timings differ)
    assert drop(b) == drop(plain)
