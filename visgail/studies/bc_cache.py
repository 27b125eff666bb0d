"""Behavioural Cloning runs kept on disk, so that runs sharing a BC start train it once.

Notebook 07 starts most of its adversarial runs from a BC policy, and several runs (the
reward forms, AIRL, TRPO, the shared encoder) start from the same one: the same policy
architecture and initial weights, the same demonstrations, the same ``BCConfig`` and
seed. ``cached_train_bc`` trains such a policy once and stores the weights under a key of
everything ``visgail.learn.bc.train_bc`` reads; a later call with the same key loads them.
Training is deterministic given those inputs, so a loaded policy holds the weights the
training would have produced, bit for bit (``tests/test_bc_cache.py`` checks it).

The key (``bc_key``) is a SHA-256 over the policy's ``repr`` (its architecture) and its
parameters and buffers before training, every field of the dataset (arrays by dtype,
shape and bytes), the config's fields, the seed, and ``code_version()`` (any edit of the
library starts afresh). Files are ``visgail.learn.checkpoint`` files (atomic, weights-only
loading); an unreadable, foreign or mismatched file is trained again and overwritten.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from visgail.learn.bc import BCConfig, train_bc
from visgail.learn.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from visgail.studies.sweep import code_version

KIND = "bc_start"
"""The checkpoint kind of a cached BC policy."""


def _update(digest: Any, value: Any) -> None:
    if isinstance(value, np.ndarray):
        digest.update(f"{value.dtype.str}{value.shape}".encode())
        digest.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, torch.Tensor):
        _update(digest, value.detach().cpu().numpy())
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for field in dataclasses.fields(value):
            digest.update(field.name.encode() + b"\0")
            _update(digest, getattr(value, field.name))
    else:
        digest.update(json.dumps(value, sort_keys=True, default=repr).encode())
    digest.update(b"\0")


def bc_key(policy: torch.nn.Module, dataset: Any, config: BCConfig, seed: int) -> str:
    """24 hex digits naming one BC training: ``policy`` as it is now (architecture and
    weights), ``dataset`` (a dataclass of arrays, e.g. ``ExpertDataset``), ``config`` and
    ``seed``, under this ``code_version()``."""
    digest = hashlib.sha256()
    _update(digest, repr(policy))
    for name, tensor in policy.state_dict().items():
        digest.update(name.encode() + b"\0")
        _update(digest, tensor)
    for part in (dataset, config, seed, code_version()):
        _update(digest, part)
    return digest.hexdigest()[:24]


def cached_train_bc(
    policy: torch.nn.Module, dataset: Any, config: BCConfig, *, seed: int, cache_dir: str | Path | None
) -> bool:
    """``train_bc(policy, dataset, config, seed=seed)``, or, when ``cache_dir`` holds that
    training's result (``bc_key``), its weights loaded into ``policy``. With ``cache_dir``
    ``None`` it always trains and stores nothing. Returns whether the weights were loaded."""
    if cache_dir is None:
        train_bc(policy, dataset, config, seed=seed, progress=False)
        return False
    key = bc_key(policy, dataset, config, seed)
    path = Path(cache_dir) / f"{KIND}-{key}.pt"
    initial = {k: v.clone() for k, v in policy.state_dict().items()}
    try:
        state = load_checkpoint(path, expect_kind=KIND).state
        if state.get("key") == key:
            policy.load_state_dict(state["policy"])
            return True
    except (CheckpointError, KeyError, RuntimeError, TypeError, AttributeError):
        policy.load_state_dict(initial)  # a failed load may have copied some tensors
    train_bc(policy, dataset, config, seed=seed, progress=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(path, kind=KIND, state={"key": key, "policy": policy.state_dict()})
    return False
