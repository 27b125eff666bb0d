"""The kernel floor of a GAIL iteration: each layer's FLOPs at the best rate torch reaches
for that layer on this machine.

The matmul floor of ``bench_train.py`` prices every FLOP at a 2048x2048 float32 matmul's
rate. Torch's convolution kernels on this CPU run well below that rate, so the kernel
floor prices each layer's FLOPs at the best rate that layer itself reaches here instead:

1. ``LayerRecorder`` replays an iteration and sorts the FLOPs of every convolution and
   matrix product (forward, backward and the Fisher products' ``jvp`` / ``vjp``; counted
   with ``torch.utils.flop_counter``'s own formulas) by layer and pass. A convolution is
   known by its weight's shape; its passes are ``fwd``, ``bwd`` (weight gradient only, as
   for the first layer, whose input is the frame) and ``bwd+input``. A matrix product is
   known by the ``(out, in)`` shape of the ``nn.Linear`` whose weight, or weight gradient,
   it multiplies: ``addmm`` is its ``fwd``, ``mm`` its ``bwd+input``. Anything else goes
   to ``"other"``.
2. ``best_rate`` times each (layer, pass) alone, the forward as in training (autograd
   recording) and the backward repeated on one retained graph, at several batch sizes and,
   for convolutions, in both memory formats (contiguous and channels-last). It keeps the
   highest rate. ``bench_train.py`` measures every (layer, pass) twice, after the first
   timed iteration and after the last (``LayerRates.remeasure``), and keeps the better
   of the two: a floor is a best case, and one measurement taken while the shared machine
   was busy would raise it (seen: a floor of 7.53 s against 4.49-5.12 s in other runs).
3. ``kernel_floor_s = sum(FLOPs of (layer, pass) / its best rate)``. ``"other"`` is priced
   at the matmul rate. A pass that ran on bfloat16 inputs (``precision="bf16"``'s
   autocast) is its own entry, ``fwd-bf16`` and so on, timed under bfloat16 autocast; the
   float32 passes of such an iteration (TRPO's Fisher products) keep float32 rates.

The floor assumes that each layer runs at its best batch size and format. No single
training loop can do that for every layer at once, so the floor is a bound. It is also
honest about this CPU's slow convolutions, which the matmul floor is not.
"""

from __future__ import annotations

import statistics
import time
from collections import defaultdict
from collections.abc import Iterable

import torch
from torch import nn
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils.flop_counter import FlopCounterMode, flop_registry

aten = torch.ops.aten
CONV_OPS = {aten.convolution, aten.convolution_backward}
MATMUL_OPS = {aten.mm, aten.addmm, aten.bmm, aten.baddbmm}
BATCHES_CONV = (64, 256, 1024)
BATCHES_LINEAR = (64, 256, 1024, 4096)
BF16 = "-bf16"
"""Suffix of a pass that ran in bfloat16 (``fwd-bf16``, ...): its rate is timed under
bfloat16 autocast."""


def layer_key(module: nn.Module) -> str | None:
    """``"conv W0xW1xW2xW3"`` or ``"linear OUTxIN"`` for a layer of ours, else None."""
    if isinstance(module, nn.Conv2d):
        return "conv " + "x".join(map(str, module.weight.shape))
    if isinstance(module, nn.Linear):
        return f"linear {module.out_features}x{module.in_features}"
    return None


class LayerRecorder(TorchDispatchMode):
    """FLOPs of every convolution and matrix product while active, by layer (module
    docstring). ``layers`` maps each key to one module of that shape; ``inputs`` keeps a
    convolution's per-frame input shape, as first seen."""

    def __init__(self, modules: Iterable[nn.Module]) -> None:
        super().__init__()
        self.layers: dict[str, nn.Module] = {}
        for m in modules:
            key = layer_key(m)
            if key is not None:
                self.layers.setdefault(key, m)
        self.linear_shapes = {tuple(m.weight.shape): k for k, m in self.layers.items() if isinstance(m, nn.Linear)}
        self.flops: dict[str, float] = defaultdict(float)
        self.inputs: dict[str, tuple[int, ...]] = {}

    def _conv_key(self, func, args) -> str:
        forward = func._overloadpacket is aten.convolution
        weight = args[1] if forward else args[2]
        key = "conv " + "x".join(map(str, weight.shape))
        if forward:
            self.inputs.setdefault(key, tuple(args[0].shape[1:]))
        if key not in self.layers:
            return "other"
        return f"{key} {'fwd' if forward else 'bwd+input' if args[-1][0] else 'bwd'}"

    def _matmul_key(self, func, args, out) -> str:
        for t in (args[-1], out, args[-2]):
            shape = tuple(t.shape[-2:])
            for s in (shape, shape[::-1]):
                if s in self.linear_shapes:
                    return f"{self.linear_shapes[s]} {'fwd' if func._overloadpacket is aten.addmm else 'bwd+input'}"
        return "other"

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        out = func(*args, **kwargs)
        packet = func._overloadpacket
        if packet in flop_registry and (packet in CONV_OPS or packet in MATMUL_OPS):
            flops = flop_registry[packet](*args, **kwargs, out_val=out)
            key = self._conv_key(func, args) if packet in CONV_OPS else self._matmul_key(func, args, out)
            if key != "other" and any(isinstance(a, torch.Tensor) and a.dtype == torch.bfloat16 for a in args):
                key += BF16  # run in bfloat16 (autocast): priced at the layer's bfloat16 rate
            self.flops[key] += flops
        elif packet in flop_registry:
            self.flops["other"] += flop_registry[packet](*args, **kwargs, out_val=out)
        return out


def _time_step(step, seconds: float) -> float:
    step()
    times: list[float] = []
    end = time.perf_counter() + seconds
    while time.perf_counter() < end or len(times) < 3:
        t = time.perf_counter()
        step()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def best_rate(
    module: nn.Module, input_shape: tuple[int, ...], kind: str, seconds: float = 0.3, max_batch: int | None = None
) -> dict:
    """The best FLOP rate of pass ``kind`` (``fwd``, ``bwd``, ``bwd+input``, each also with
    the ``-bf16`` suffix: under bfloat16 autocast) of ``module`` (a fresh copy) over the
    batch sizes (up to ``max_batch``) and, for convolutions, the memory formats of the
    module docstring."""
    low = kind.endswith(BF16)
    kind = kind.removesuffix(BF16)
    conv = isinstance(module, nn.Conv2d)
    layer = type(module)(**_layer_args(module))
    formats = (torch.contiguous_format, torch.channels_last) if conv else (torch.contiguous_format,)
    batches = [b for b in (BATCHES_CONV if conv else BATCHES_LINEAR) if max_batch is None or b <= max_batch]
    best = {"gflop_s": 0.0}
    for batch in batches or [max_batch]:
        for fmt in formats:
            net = layer.to(memory_format=fmt) if conv else layer
            x = torch.randn(batch, *input_shape)
            x = x.contiguous(memory_format=fmt) if conv else x
            x.requires_grad_(kind == "bwd+input")
            wrt = [*net.parameters(), *([x] if kind == "bwd+input" else [])]
            cast = torch.autocast("cpu", dtype=torch.bfloat16, enabled=low)
            if kind == "fwd":

                def step(x=x, net=net, cast=cast):
                    with cast:
                        net(x)

            else:
                with cast:
                    out = net(x)
                grad = torch.ones_like(out)

                def step(out=out, grad=grad, wrt=wrt):
                    torch.autograd.grad(out, wrt, grad, retain_graph=True)

            with FlopCounterMode(display=False) as counter:
                step()
            rate = counter.get_total_flops() / _time_step(step, seconds) / 1e9
            if rate > best["gflop_s"]:
                best = {"gflop_s": rate, "batch": batch, "channels_last": fmt is torch.channels_last}
    return best


def _layer_args(module: nn.Module) -> dict:
    if isinstance(module, nn.Conv2d):
        return dict(
            in_channels=module.in_channels,
            out_channels=module.out_channels,
            kernel_size=module.kernel_size,
            stride=module.stride,
            padding=module.padding,
        )
    return dict(in_features=module.in_features, out_features=module.out_features)


class LayerRates:
    """``best_rate`` per layer key, measured on first use and kept (one per thread count);
    ``remeasure`` times every kept one again and keeps the faster."""

    def __init__(self, seconds: float = 0.3, max_batch: int | None = None) -> None:
        self.seconds, self.max_batch = seconds, max_batch
        self.rates: dict[tuple[str, str], dict] = {}
        self.layers: dict[tuple[str, str], tuple[nn.Module, tuple[int, ...]]] = {}

    def get(self, key: str, module: nn.Module, input_shape: tuple[int, ...], kind: str) -> dict:
        if (key, kind) not in self.rates:
            self.rates[key, kind] = best_rate(module, input_shape, kind, self.seconds, self.max_batch)
            self.rates[key, kind]["measurements"] = 1
            self.layers[key, kind] = (module, input_shape)
        return self.rates[key, kind]

    def remeasure(self) -> None:
        for (key, kind), (module, shape) in self.layers.items():
            old, new = self.rates[key, kind], best_rate(module, shape, kind, self.seconds, self.max_batch)
            self.rates[key, kind] = (new if new["gflop_s"] > old["gflop_s"] else old) | {
                "measurements": old["measurements"] + 1
            }


def reprice(row: dict, rates: LayerRates) -> dict:
    """``row``'s ``kernel_floor_s``, ``kernel_ratio`` and ``kernel_layers`` again, each
    layer's GFLOP at its rate in ``rates`` now (after ``remeasure``)."""
    layers = {}
    for key, old in row["kernel_layers"].items():
        rate = old if key == "other" else rates.rates[tuple(key.rsplit(" ", 1))]
        layers[key] = {**old, **rate, "floor_s": old["gflop"] / rate["gflop_s"]}
    floor = sum(v["floor_s"] for v in layers.values())
    return {"kernel_floor_s": floor, "kernel_ratio": row["iteration_s"] / floor, "kernel_layers": layers}


def kernel_floor(recorder: LayerRecorder, matmul_gflop_s: float, rates: LayerRates | None = None) -> dict:
    """The floor of the recorded FLOPs: per layer its GFLOP, best rate and floor seconds,
    and the total ``floor_s``."""
    rates = LayerRates() if rates is None else rates
    layers: dict[str, dict] = {}
    for key, flops in sorted(recorder.flops.items()):
        if key == "other":
            rate = {"gflop_s": matmul_gflop_s, "batch": None, "channels_last": None, "priced_as": "matmul"}
        else:
            layer, kind = key.rsplit(" ", 1)
            module = recorder.layers[layer]
            shape = recorder.inputs.get(layer) if isinstance(module, nn.Conv2d) else (module.in_features,)
            rate = rates.get(layer, module, shape, kind)
        layers[key] = {"gflop": flops / 1e9, **rate, "floor_s": flops / (rate["gflop_s"] * 1e9)}
    return {"floor_s": sum(v["floor_s"] for v in layers.values()), "layers": layers}
