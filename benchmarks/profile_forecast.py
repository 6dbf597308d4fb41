"""Where the paper-size forward's time goes at batch 1, and two kernel alternatives, on this CPU.

    .venv/bin/python benchmarks/profile_forecast.py [--threads 2]

Prints the paced (50 ms between calls) p50/p90 of the bf16 forward with the default attention kernel, the
math kernel and tanh GELU, then a torch.profiler table of the default. Random weights: only speed is measured.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import time
from collections.abc import Callable, Iterator

import torch
import torch.nn.functional as F
from torch.nn.attention import SDPBackend, sdpa_kernel
from torch.profiler import ProfilerActivity, profile

import assistive_teleop.model.network as network
from assistive_teleop.model import ForecastTransformer
from assistive_teleop.train.presets import get_preset


def bf16_model() -> ForecastTransformer:
    m = ForecastTransformer(get_preset("paper").model).eval()
    for name, child in m.named_children():
        if name != "normalizer":
            child.to(torch.bfloat16)
    return m


def paced_ms(f: Callable[[], object], iters: int = 40) -> tuple[float, float]:
    for _ in range(10):
        f()
    ts = []
    for _ in range(iters):
        time.sleep(0.05)
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    ts.sort()
    return 1000 * ts[iters // 2], 1000 * ts[int(iters * 0.9)]


@contextlib.contextmanager
def tanh_gelu() -> Iterator[None]:
    exact = F.gelu

    def gelu(x: torch.Tensor) -> torch.Tensor:
        return exact(x, approximate="tanh")

    network.F.gelu = gelu  # type: ignore[assignment]
    try:
        yield
    finally:
        network.F.gelu = exact


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    m, T = bf16_model(), 400
    s, a = torch.randn(1, T, 36), torch.randn(1, T, 8)
    tok, obs = torch.zeros(1, T, dtype=torch.long), torch.zeros(1, T, dtype=torch.bool)
    obs[:, :250] = True

    def forward(ctx: Callable[[], contextlib.AbstractContextManager[None]] = contextlib.nullcontext) -> object:
        with torch.inference_mode(), torch.autocast("cpu", dtype=torch.bfloat16), ctx():
            return m(s, a, tok, obs)

    variants: dict[str, Callable[[], contextlib.AbstractContextManager[None]]] = {
        "default (flash attention, exact GELU)": contextlib.nullcontext,
        "math attention kernel": lambda: sdpa_kernel(SDPBackend.MATH),
        "tanh GELU": tanh_gelu,
    }
    for name, ctx in variants.items():
        p50, p90 = paced_ms(functools.partial(forward, ctx))
        print(f"{name:40s} paced p50 {p50:6.2f} ms  p90 {p90:6.2f} ms")
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(10):
            forward()
    print("10 calls:")
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=8))


if __name__ == "__main__":
    main()
