"""Checkpoints: round trip, RNG capture, atomic writes, and every kind of bad file."""

import random
from dataclasses import dataclass, field

import numpy as np
import pytest
import torch

from visgail.learn import checkpoint as ck
from visgail.learn.adversarial import GANConfig, WGANConfig
from visgail.learn.bc import BCConfig
from visgail.learn.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from visgail.learn.nets import FlatEncoder, Policy


@dataclass(frozen=True)
class Outer:
    disc: GANConfig | WGANConfig = field(default_factory=WGANConfig)
    goal: tuple[int, int] | None = None
    bc: BCConfig = field(default_factory=BCConfig)


def _policy(seed=0):
    torch.manual_seed(seed)
    return Policy(FlatEncoder(3), discrete=False)


def test_round_trip_restores_weights_config_and_metrics(tmp_path):
    pol = _policy(0)
    metrics = [{"loss": np.float64(0.5), "step": np.int64(3)}, {"loss": 0.25, "step": 4}]
    path = save_checkpoint(
        tmp_path / "sub" / "bc.pt",
        kind="bc",
        config=GANConfig(lr=1e-3),
        state={"policy": pol.state_dict(), "metrics": metrics, "iteration": 7, "name": "x", "shape": (2, 3)},
    )
    got = load_checkpoint(path, expect_kind="bc")
    assert got.kind == "bc" and got.version == ck.VERSION and got.path == path
    assert got.config_type == "GANConfig"
    assert ck.config_from_dict(GANConfig, got.config) == GANConfig(lr=1e-3)
    assert got.state["metrics"] == [{"loss": 0.5, "step": 3}, {"loss": 0.25, "step": 4}]
    assert type(got.state["metrics"][0]["loss"]) is float
    assert got.state["iteration"] == 7 and got.state["shape"] == (2, 3)
    assert got.state["policy"]._metadata == pol.state_dict()._metadata  # module versions survive
    other = _policy(1)
    other.load_state_dict(got.state["policy"])
    x = torch.randn(5, 3)
    assert torch.equal(other(x).mean, pol(x).mean)


def test_config_dicts_round_trip_and_reject_unknown_fields():
    for cfg in (GANConfig(betas=(0.5, 0.9)), WGANConfig(clip=0.05), BCConfig(epochs=3, loss="mse")):
        d = ck.config_to_dict(cfg)
        assert isinstance(d, dict) and all(isinstance(k, str) for k in d)
        assert ck.config_from_dict(type(cfg), d) == cfg
    d = ck.config_to_dict(GANConfig())
    d["betas"] = list(d["betas"])  # as JSON would give it back
    assert ck.config_from_dict(GANConfig, d).betas == (0.9, 0.999)
    assert ck.config_from_dict(BCConfig, {"epochs": 5}) == BCConfig(epochs=5)
    for outer in (Outer(WGANConfig(clip=0.1), (5, 5), BCConfig(epochs=2)), Outer(GANConfig(lr=1.0))):
        assert ck.config_from_dict(Outer, ck.config_to_dict(outer)) == outer  # nested, and the union resolved
    with pytest.raises(ValueError, match="no field.*bogus"):
        ck.config_from_dict(BCConfig, {"bogus": 1})
    with pytest.raises(TypeError):
        ck.config_to_dict({"not": "a dataclass"})


def test_capture_and_restore_rng_states(tmp_path):
    rng = np.random.default_rng(123)
    rng.normal(size=3)
    state = ck.capture_rng({"env": rng})
    save_checkpoint(tmp_path / "r.pt", kind="rng", state={"rng": state})
    first = (random.random(), torch.rand(3), rng.normal(size=3))
    ck.restore_rng(load_checkpoint(tmp_path / "r.pt").state["rng"], {"env": rng})
    second = (random.random(), torch.rand(3), rng.normal(size=3))
    assert first[0] == second[0] and torch.equal(first[1], second[1]) and np.array_equal(first[2], second[2])
    copy = ck.generator_from_state(state["numpy"]["env"])
    ck.restore_rng(state, {"env": rng})
    assert np.array_equal(copy.integers(0, 1000, 10), rng.integers(0, 1000, 10))
    with pytest.raises(KeyError, match="other"):
        ck.restore_rng(state, {"other": np.random.default_rng(0)})


def test_failed_write_leaves_old_file_intact(tmp_path, monkeypatch):
    path = tmp_path / "c.pt"
    save_checkpoint(path, kind="bc", state={"v": 1})

    def broken_save(obj, f, *a, **k):
        f.write(b"PK\x03\x04 half a checkpoint")
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        save_checkpoint(path, kind="bc", state={"v": 2})
    monkeypatch.undo()
    assert load_checkpoint(path).state == {"v": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.pt"]  # no temp file left


def test_values_weights_only_refuses_fail_at_save_time(tmp_path):
    path = tmp_path / "c.pt"
    save_checkpoint(path, kind="bc", state={"v": 1})
    with pytest.raises(TypeError, match=r"state\['obs'\].*ndarray.*torch.Tensor"):
        save_checkpoint(path, kind="bc", state={"obs": np.zeros(3)})
    with pytest.raises(TypeError, match=r"state\['f'\]"):
        save_checkpoint(path, kind="bc", state={"f": lambda: 0})
    with pytest.raises(ValueError, match="kind"):
        save_checkpoint(path, kind="", state={})
    assert load_checkpoint(path).state == {"v": 1}


def _bad(tmp_path, name, writer):
    path = tmp_path / name
    writer(path)
    with pytest.raises(CheckpointError) as info:
        load_checkpoint(path, expect_kind="bc")
    assert str(path) in str(info.value)
    return str(info.value)


def test_corrupt_truncated_and_foreign_files_are_rejected(tmp_path):
    good = save_checkpoint(tmp_path / "good.pt", kind="bc", state={"w": torch.arange(1000.0)})
    blob = good.read_bytes()
    msg = _bad(tmp_path, "trunc.pt", lambda p: p.write_bytes(blob[: len(blob) // 2]))
    assert "not a readable checkpoint" in msg
    _bad(tmp_path, "empty.pt", lambda p: p.write_bytes(b""))
    _bad(tmp_path, "noise.pt", lambda p: p.write_bytes(np.random.default_rng(0).bytes(4096)))
    msg = _bad(tmp_path, "tensor.pt", lambda p: torch.save(torch.zeros(3), p))
    assert "not a visgail checkpoint" in msg
    _bad(tmp_path, "dict.pt", lambda p: torch.save({"state_dict": {}}, p))
    msg = _bad(tmp_path, "object.pt", lambda p: torch.save(BCConfig(), p))  # weights_only refuses it
    assert "weights-only" in msg
    msg = _bad(tmp_path, "gail.pt", lambda p: save_checkpoint(p, kind="gail", state={}))
    assert "'gail'" in msg and "'bc'" in msg
    newer = {
        "format": ck.FORMAT,
        "version": ck.VERSION + 1,
        "kind": "bc",
        "config_type": None,
        "config": None,
        "state": {},
    }
    assert "version" in _bad(tmp_path, "newer.pt", lambda p: torch.save(newer, p))
    with pytest.raises(CheckpointError, match="no checkpoint at"):
        load_checkpoint(tmp_path / "missing.pt")
