"""Checkpoints: atomic, versioned files that ``torch.load(weights_only=True)`` can read.

A checkpoint file is a ``torch.save`` of one dict::

    {"format": "visgail-checkpoint", "version": 1, "kind": "bc" | "gail" | ...,
     "config_type": "BCConfig" | None, "config": {field: value} | None, "state": {...}}

``state`` holds only what the weights-only unpickler accepts: tensors, ``str``/``int``/
``float``/``bool``/``None`` and lists, tuples and dicts of them (``state_dict()``s, metric
lists, the RNG states of ``capture_rng``). ``save_checkpoint`` checks this before writing,
so a bad value fails at save time, not at load time.

Writes are atomic: the file goes to a temporary file in the same directory, is fsynced,
then ``os.replace``d over the target; a crash mid-write leaves the old file intact.
``load_checkpoint`` turns every way a file can be wrong (missing, truncated, corrupt, not
ours, another kind, a newer version) into a ``CheckpointError`` naming the path.
"""

from __future__ import annotations

import dataclasses
import os
import random
import types
import typing
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from visgail.atomic import atomic_write

FORMAT = "visgail-checkpoint"
VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint file is missing, unreadable, not ours, or not the kind asked for."""


@dataclass(frozen=True)
class Checkpoint:
    """A loaded checkpoint."""

    path: Path
    """Where it was read from."""
    kind: str
    """What it holds, e.g. ``"bc"`` or ``"gail"`` (chosen by the writer)."""
    version: int
    """Format version it was written with."""
    config_type: str | None
    """Class name of the config it was saved with (``None`` if none was given)."""
    config: dict[str, Any] | None
    """That config as a plain dict (``config_from_dict`` rebuilds it)."""
    state: dict[str, Any]
    """The saved state."""


# ---------------------------------------------------------------- configs as plain dicts


def config_to_dict(config: Any) -> dict[str, Any]:
    """A dataclass instance (nested ones included) as a plain ``{field: value}`` dict."""
    if not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise TypeError(f"expected a dataclass instance, got {type(config).__name__}")
    return dataclasses.asdict(config)


def _coerce(hint: Any, value: Any) -> Any:
    """Undo what plain containers lose: tuples stored as lists, nested dataclasses."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None:
            return None
        args = [a for a in typing.get_args(hint) if a is not type(None)]
        if isinstance(value, dict):  # a union of dataclasses: the one whose fields match
            for arg in args:
                if dataclasses.is_dataclass(arg) and set(value) <= {f.name for f in dataclasses.fields(arg)}:
                    return config_from_dict(arg, value)
        return _coerce(args[0], value) if len(args) == 1 else value
    if isinstance(hint, type) and dataclasses.is_dataclass(hint) and isinstance(value, dict):
        return config_from_dict(hint, value)
    if (origin is tuple or hint is tuple) and isinstance(value, (list, tuple)):
        return tuple(value)
    return value


def config_from_dict(cls: type, data: dict[str, Any]) -> Any:
    """Rebuild dataclass ``cls`` from ``config_to_dict``'s output. Fields missing from
    ``data`` take their defaults; unknown fields are an error (naming them)."""
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise TypeError(f"expected a dataclass type, got {cls!r}")
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{cls.__name__} has no field(s) {unknown}: its fields are {sorted(names)}")
    hints = typing.get_type_hints(cls)
    return cls(**{k: _coerce(hints.get(k), v) for k, v in data.items()})


# ---------------------------------------------------------------- random number generators


def generator_state(rng: np.random.Generator) -> dict[str, Any]:
    """A numpy ``Generator``'s bit-generator state: a plain dict of str and int."""
    return rng.bit_generator.state


def generator_from_state(state: dict[str, Any]) -> np.random.Generator:
    """A new numpy ``Generator`` continuing from ``generator_state``'s output."""
    bit_gen_cls = getattr(np.random, str(state["bit_generator"]), None)
    if bit_gen_cls is None:
        raise ValueError(f"unknown numpy bit generator {state['bit_generator']!r}")
    bit_gen = bit_gen_cls()
    bit_gen.state = state
    return np.random.Generator(bit_gen)


def capture_rng(generators: dict[str, np.random.Generator] | None = None) -> dict[str, Any]:
    """The global RNG states (python ``random``, torch CPU, torch CUDA if present) and
    the states of the named numpy ``generators``, in a weights-only-loadable form."""
    state: dict[str, Any] = {
        "python": random.getstate(),
        "torch": torch.get_rng_state(),
        "numpy": {name: generator_state(g) for name, g in (generators or {}).items()},
    }
    if torch.cuda.is_available():
        state["torch_cuda"] = torch.cuda.get_rng_state_all()
    return state


def restore_rng(state: dict[str, Any], generators: dict[str, np.random.Generator] | None = None) -> None:
    """Put back what ``capture_rng`` captured; each named generator in ``generators`` is
    set to its saved state in place (every name must have been captured)."""
    version, internal, gauss = state["python"]
    random.setstate((version, tuple(internal), gauss))
    torch.set_rng_state(state["torch"])
    if "torch_cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["torch_cuda"])
    for name, g in (generators or {}).items():
        if name not in state["numpy"]:
            raise KeyError(f"no saved state for generator {name!r}: saved are {sorted(state['numpy'])}")
        g.bit_generator.state = state["numpy"][name]


def arrays_to_tensors(value: Any) -> Any:
    """``value`` with every numpy array inside dicts, lists and tuples made a tensor (a
    copy), so that a state of numpy arrays (e.g. ``World.state_dict``) can be saved."""
    if isinstance(value, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(value).copy())
    if isinstance(value, dict):
        return {k: arrays_to_tensors(v) for k, v in value.items()}
    if type(value) in (list, tuple):
        return type(value)(arrays_to_tensors(v) for v in value)
    return value


def tensors_to_arrays(value: Any) -> Any:
    """The inverse of ``arrays_to_tensors``: every tensor made a numpy array."""
    if isinstance(value, torch.Tensor):
        return value.numpy().copy()
    if isinstance(value, dict):
        return {k: tensors_to_arrays(v) for k, v in value.items()}
    if type(value) in (list, tuple):
        return type(value)(tensors_to_arrays(v) for v in value)
    return value


# ---------------------------------------------------------------- saving and loading

_ATOMS = (str, int, float, bool, type(None))


def _plain(value: Any, where: str) -> Any:
    """``value`` with numpy scalars made Python scalars; raises ``TypeError`` naming the
    place of anything the weights-only unpickler would refuse."""
    if isinstance(value, torch.Tensor) or type(value) in _ATOMS or isinstance(value, torch.Size):
        return value
    if isinstance(value, np.generic) and value.ndim == 0:
        return value.item()
    if isinstance(value, (dict, OrderedDict)):
        out = type(value)() if isinstance(value, OrderedDict) else {}
        for k, v in value.items():
            if type(k) not in _ATOMS:
                raise TypeError(f"checkpoint key {where}[{k!r}] is a {type(k).__name__}: use str or int keys")
            out[k] = _plain(v, f"{where}[{k!r}]")
        if isinstance(getattr(value, "_metadata", None), dict):
            out._metadata = value._metadata  # a state_dict's per-module versions (plain dicts)
        return out
    if isinstance(value, (list, tuple)) and type(value) in (list, tuple):
        return type(value)(_plain(v, f"{where}[{i}]") for i, v in enumerate(value))
    hint = " (use a torch.Tensor)" if isinstance(value, np.ndarray) else ""
    raise TypeError(f"checkpoint value {where} is a {type(value).__module__}.{type(value).__name__}{hint}")


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return  # not possible on every platform; the file itself is already synced
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def save_checkpoint(path: str | Path, *, kind: str, state: dict[str, Any], config: Any | None = None) -> Path:
    """Write ``state`` (and ``config``, a dataclass instance) to ``path`` atomically."""
    if not isinstance(kind, str) or not kind:
        raise ValueError(f"kind must be a non-empty string, got {kind!r}")
    if not isinstance(state, dict):
        raise TypeError(f"state must be a dict, got {type(state).__name__}")
    payload = {
        "format": FORMAT,
        "version": VERSION,
        "kind": kind,
        "config_type": None if config is None else type(config).__name__,
        "config": None if config is None else _plain(config_to_dict(config), "config"),
        "state": _plain(state, "state"),
    }
    path = Path(path)
    with atomic_write(path) as f:
        torch.save(payload, f)
    _fsync_dir(path.parent)
    return path


def load_checkpoint(
    path: str | Path, *, expect_kind: str | None = None, map_location: str | torch.device = "cpu"
) -> Checkpoint:
    """Read a checkpoint written by ``save_checkpoint`` (weights-only unpickling); with
    ``expect_kind``, a checkpoint of another kind is an error."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    try:
        payload = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as e:  # torch raises RuntimeError, UnpicklingError, EOFError, ... here
        raise CheckpointError(
            f"{path} is not a readable checkpoint (truncated, corrupt, or holding objects that "
            f"weights-only loading refuses): {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
        ) from e
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(
            f"{path} is not a visgail checkpoint (it holds a {type(payload).__name__} without "
            f"the {FORMAT!r} format marker)"
        )
    missing = sorted({"version", "kind", "config_type", "config", "state"} - payload.keys())
    if missing:
        raise CheckpointError(f"{path} is a damaged visgail checkpoint: missing {missing}")
    if not isinstance(payload["version"], int) or payload["version"] > VERSION:
        raise CheckpointError(f"{path} has checkpoint version {payload['version']!r}; this code reads up to {VERSION}")
    if expect_kind is not None and payload["kind"] != expect_kind:
        raise CheckpointError(f"{path} is a {payload['kind']!r} checkpoint, expected {expect_kind!r}")
    return Checkpoint(
        path, payload["kind"], payload["version"], payload["config_type"], payload["config"], payload["state"]
    )
