"""Training throughput (samples/s) of a preset on synthetic windows: bf16 autocast vs fp32, 1 and 2 threads.

Also times one attention layer's forward + backward at the preset's shape with the CPU flash kernel in bf16
and in fp32 (why training runs attention in fp32 on CPU, ``model/network.py``).

    .venv/bin/python benchmarks/bench_train.py [--preset cpu] [--steps 10]

Writes benchmarks/results/train_<preset>.json.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch.nn.attention import SDPBackend, sdpa_kernel

from assistive_teleop.data.windows import WindowSampler, window_statistics
from assistive_teleop.model import ForecastTransformer, Normalizer, forecast_loss
from assistive_teleop.train.loop import autocast, batch_to_torch, bf16_supported
from assistive_teleop.train.presets import get_preset
from assistive_teleop.train.synthetic import synthetic_episodes

RESULTS = Path(__file__).parent / "results"


def attention_ms(preset_name: str, dtype: torch.dtype, steps: int = 10) -> float:
    """Forward + backward of the flash attention kernel at the preset's training shape, ms."""
    preset = get_preset(preset_name)
    cfg = preset.model
    shape = (preset.batch_size, cfg.n_head, preset.window, cfg.n_embd // cfg.n_head)
    q, k, v = (torch.randn(shape, dtype=dtype, requires_grad=True) for _ in range(3))
    with sdpa_kernel(SDPBackend.FLASH_ATTENTION):
        for i in range(steps + 2):
            if i == 2:
                t = time.perf_counter()
            F.scaled_dot_product_attention(q, k, v, is_causal=True).sum().backward()
    return (time.perf_counter() - t) / steps * 1000


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="cpu")
    ap.add_argument("--steps", type=int, default=10)
    args = ap.parse_args()
    preset = get_preset(args.preset)
    cfg = preset.model
    sampler = WindowSampler(synthetic_episodes(30), preset.window, preset.past_range, cfg.position_resolution,
                            cfg.num_position_tokens)  # fmt: skip
    norm = Normalizer(**window_statistics(sampler, 256))
    rng = np.random.default_rng(0)
    batches = [batch_to_torch(sampler.sample(preset.batch_size, rng), torch.device("cpu")) for _ in range(4)]
    results = {}
    for threads in (1, 2):
        torch.set_num_threads(threads)
        for bf16 in (False, True):
            if bf16 and not bf16_supported(torch.device("cpu")):
                continue
            torch.manual_seed(0)
            model = ForecastTransformer(cfg, norm).train()
            opt = torch.optim.AdamW(model.parameters(), lr=1e-4)

            def step(
                i: int, model: ForecastTransformer = model, opt: torch.optim.Optimizer = opt, bf16: bool = bf16
            ) -> None:
                b = batches[i % len(batches)]
                with autocast(torch.device("cpu"), bf16):
                    s, a = model(b["state"], b["action"], b["tokens"], b["observed"])
                loss, _ = forecast_loss(s, a, b["state"], b["action"], b["loss_mask"], b["object_mask"], b["extents"],
                                        preset.loss)  # fmt: skip
                opt.zero_grad()
                loss.backward()
                opt.step()

            for i in range(2):
                step(i)
            t = time.perf_counter()
            for i in range(args.steps):
                step(i)
            dt = (time.perf_counter() - t) / args.steps
            key = f"threads{threads}_{'bf16' if bf16 else 'fp32'}"
            results[key] = {"s_per_step": dt, "samples_per_s": preset.batch_size / dt}
            print(
                f"{preset.name} batch {preset.batch_size} {key:16s} {dt * 1000:7.1f} ms/step "
                f"{preset.batch_size / dt:7.1f} samples/s"
            )
    torch.set_num_threads(1)
    attention = {
        str(dt).removeprefix("torch."): attention_ms(args.preset, dt) for dt in (torch.bfloat16, torch.float32)
    }
    print(f"attention fwd+bwd, 1 thread: bf16 {attention['bfloat16']:.1f} ms, fp32 {attention['float32']:.1f} ms "
          f"(bf16 / fp32 = {attention['bfloat16'] / attention['float32']:.2f})")  # fmt: skip
    results["attention_fwd_bwd_ms_1thread"] = attention
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / f"train_{preset.name}.json"
    out.write_text(json.dumps({"preset": preset.name, "batch_size": preset.batch_size, "steps": args.steps,
                               "results": results, "load_average_1min": os.getloadavg()[0]}, indent=2))  # fmt: skip
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
