"""Forecast latency at batch 1 in a paced 20 Hz loop: fast path vs fp32 eager vs nn.TransformerEncoder.

    .venv/bin/python benchmarks/bench_forecast.py [--ckpt DIR] [--iters 100] [--preset paper]

Prints p50/p99 latency, the ratio to the nn.TransformerEncoder reference and the fraction of the measured
matmul peak, plus the fast path's forecast error relative to fp32 on held-out synthetic windows; writes
benchmarks/results/forecast_<preset>.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from assistive_teleop import geometry, spec
from assistive_teleop.forecast import Forecaster, History
from assistive_teleop.model import ForecastTransformer, ModelConfig
from assistive_teleop.train.loop import bf16_supported
from assistive_teleop.train.presets import get_preset
from assistive_teleop.train.synthetic import synthetic_episode

RESULTS = Path(__file__).parent / "results"


def matmul_peak(dtype: torch.dtype, n: int = 2048, reps: int = 10) -> float:
    """Measured GFLOP/s of an n x n matmul."""
    a, b = torch.randn(n, n, dtype=dtype), torch.randn(n, n, dtype=dtype)
    for _ in range(3):
        a @ b
    t = time.perf_counter()
    for _ in range(reps):
        a @ b
    return 2 * n**3 * reps / (time.perf_counter() - t) / 1e9


def cpu_identity() -> dict[str, object]:
    """The CPU's model name and the vector extensions that decide the kernels (bf16 and AMX need AVX-512)."""
    model, flags = platform.processor() or platform.machine(), set()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name":
                model = value.strip()
            elif key.strip() == "flags":
                flags = set(value.split())
    wanted = ("avx2", "fma", "avx512f", "avx512_bf16", "amx_bf16", "amx_tile")
    return {"model": model, "extensions": [f for f in wanted if f in flags]}


def forward_gflop(cfg: ModelConfig, T: int) -> float:
    d = cfg.n_embd
    per_layer = 2 * T * (4 * d * d + 2 * cfg.mlp_ratio * d * d) + 2 * 2 * T * T * d  # qkv+proj, mlp, QK^T and AV
    return cfg.n_layer * per_layer / 1e9


def long_history(steps: int, seed: int = 0) -> tuple[History, np.ndarray, np.ndarray]:
    """A history of ``steps`` steps from synthetic episodes played back to back (EE path continuous enough)."""
    states: list[np.ndarray] = []
    actions: list[np.ndarray] = []
    k = seed
    while sum(len(s) for s in states) < steps + 200:
        ep = synthetic_episode(k)
        states.append(ep.state_vec)
        actions.append(ep.action_vec)
        k += 1
    S, A = np.concatenate(states), np.concatenate(actions)
    h = History()
    h.extend(S[:steps], A[:steps])
    return h, S, A


def paced(fn, iters: int, period: float = 0.05) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """p50/p99 latency of ``fn`` called at ``period`` (the control rate) and its p50 called back to back.

    The two differ on this machine by 5-8 ms; the paced number is the one a control loop sees. Also
    measured: the same pacing with the calling thread spinning instead of sleeping between calls
    (``spin_p50_ms``): session 6 measured 15.0 against 18.7 ms for the fast path, so most of the gap is the
    process going idle between calls (the vCPU wakes up cold), not the forecast.
    """
    for _ in range(5):
        fn()
    b2b = []
    for _ in range(max(10, iters // 4)):
        t = time.perf_counter()
        fn()
        b2b.append(time.perf_counter() - t)
    lat = []
    tick = time.perf_counter()
    for _ in range(iters):
        t = time.perf_counter()
        fn()
        lat.append(time.perf_counter() - t)
        tick += period
        time.sleep(max(0.0, tick - time.perf_counter()))
    spin = []
    tick = time.perf_counter()
    for _ in range(max(10, iters // 2)):
        t = time.perf_counter()
        fn()
        spin.append(time.perf_counter() - t)
        tick += period
        while time.perf_counter() < tick:
            pass
    ms = np.array(lat) * 1000
    return {
        "spin_p50_ms": float(np.percentile(np.array(spin) * 1000, 50)),
        "p50_ms": float(np.percentile(ms, 50)),
        "p99_ms": float(np.percentile(ms, 99)),
        "mean_ms": float(ms.mean()),
        "back_to_back_p50_ms": float(np.percentile(np.array(b2b) * 1000, 50)),
    }


def reference_encoder(cfg: ModelConfig) -> tuple[nn.Module, torch.Tensor]:
    layer = nn.TransformerEncoderLayer(cfg.n_embd, cfg.n_head, cfg.mlp_ratio * cfg.n_embd, dropout=0.0,
                                       activation="gelu", batch_first=True, norm_first=True)  # fmt: skip
    enc = nn.TransformerEncoder(layer, cfg.n_layer, enable_nested_tensor=False).eval()
    return enc, nn.Transformer.generate_square_subsequent_mask(cfg.block_size)


def forecast_error(fc: Forecaster, S: np.ndarray, A: np.ndarray, starts: list[int]) -> float:
    """Mean corner distance (m) of forecast actions vs the recorded ones, over held-out windows."""
    errs = []
    for s0 in starts:
        h = History()
        h.extend(S[: s0 + fc.past_steps], A[: s0 + fc.past_steps])
        f = fc.forecast(h)
        t0 = s0 + fc.past_steps
        true = A[t0 : t0 + fc.future_steps, :7]
        c = geometry.box_corners
        errs.append(
            np.linalg.norm(c(f.actions[:, :7], spec.EE_BOX_EXTENTS) - c(true, spec.EE_BOX_EXTENTS), axis=-1).mean()
        )
    return float(np.mean(errs))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--ckpt", type=Path, default=None, help="trained checkpoint (default: random init)")
    ap.add_argument("--iters", type=int, default=100)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--no-compile", action="store_true")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    preset = get_preset(args.preset)
    torch.manual_seed(0)
    if args.ckpt is not None:
        model = Forecaster.load(args.ckpt, fast=False).model
        past, future = preset.rollout_past, preset.rollout_future
    else:
        model = ForecastTransformer(preset.model).eval()
        past, future = preset.rollout_past, preset.rollout_future
    cfg = model.cfg
    T = past + future
    h, S, A = long_history(past)
    variants: dict[str, Forecaster] = {
        "fp32_eager": Forecaster(model, past, future, fast=False),
        "fast_eager": Forecaster(model, past, future, fast=True),  # a bf16 copy where bf16 is native
    }
    if not args.no_compile:
        variants["fast_compiled"] = Forecaster(model, past, future, fast=True, compile=True)
        variants["fp32_compiled"] = Forecaster(model, past, future, fast=False, compile=True)
    bf16_native = bf16_supported(torch.device("cpu"))
    peak = {"fp32": matmul_peak(torch.float32)}
    if bf16_native:  # without native bf16, a bf16 matmul is emulated and its "peak" means nothing
        peak["bf16"] = matmul_peak(torch.bfloat16)
    gflop = forward_gflop(cfg, T)
    results: dict[str, dict[str, float]] = {}
    for name, fc in variants.items():
        t = time.perf_counter()
        fc.forecast(h)  # compiles if needed
        warm = time.perf_counter() - t
        r = paced(lambda fc=fc: fc.forecast(h), args.iters)
        kind = "bf16" if fc.bf16 else "fp32"
        r["first_call_s"] = warm
        r["fraction_of_peak"] = gflop / (r["p50_ms"] / 1000) / peak[kind]
        results[name] = r
    enc, mask = reference_encoder(cfg)
    x = torch.randn(1, T, cfg.n_embd)
    with torch.inference_mode():
        ref = paced(lambda: enc(x, mask=mask[:T, :T], is_causal=True), args.iters)
    ref["fraction_of_peak"] = gflop / (ref["p50_ms"] / 1000) / peak["fp32"]
    results["nn.TransformerEncoder_fp32"] = ref
    # Accuracy of the fast path vs fp32 on held-out windows (synthetic episodes not used for training).
    starts = list(range(0, len(S) - T, max(1, (len(S) - T) // 20)))[:20]
    err = {name: forecast_error(fc, S, A, starts) for name, fc in variants.items()}
    print(f"preset {preset.name}: T = {past} + {future}, {gflop:.2f} GFLOP/forward, threads {torch.get_num_threads()}, "
          f"bf16 native: {bf16_native}")  # fmt: skip
    cpu = cpu_identity()
    print(f"cpu: {cpu['model']} ({' '.join(cpu['extensions'])})")  # type: ignore[arg-type]
    # The floor: one forward at 100% of the measured matmul peak. A latency goal below it needs fewer FLOPs or
    # another machine, not better kernels.
    floor = {kind: 1000 * gflop / p for kind, p in peak.items()}
    peaks = [f"{k} {p:.0f} GFLOP/s (forward at peak: {floor[k]:.1f} ms)" for k, p in peak.items()]
    print("matmul peak: " + ", ".join(peaks))
    base = results["nn.TransformerEncoder_fp32"]["p50_ms"]
    for name, r in results.items():
        line = f"{name:28s} p50 {r['p50_ms']:7.2f} ms  p99 {r['p99_ms']:7.2f} ms  x{base / r['p50_ms']:5.2f} vs encoder"
        line += f"  (back to back {r['back_to_back_p50_ms']:6.2f} ms, spinning {r['spin_p50_ms']:6.2f} ms)"
        line += f"  {100 * r['fraction_of_peak']:5.1f}% of peak"
        if name in err:
            rel = (err[name] - err["fp32_eager"]) / err["fp32_eager"]
            line += f"  forecast err {1000 * err[name]:.2f} mm ({100 * rel:+.2f}% vs fp32)"
        print(line)
    fast = "fast_compiled" if "fast_compiled" in results else "fast_eager"
    r, rel = results[fast], abs(err[fast] - err["fp32_eager"]) / err["fp32_eager"]
    met = r["p50_ms"] <= 10 and r["p99_ms"] <= 15 and base / r["p50_ms"] >= 4 and rel <= 0.01
    print(f"goal (p50 <= 10 ms, p99 <= 15 ms, >= 4x the encoder, error within 1% of fp32): "
          f"{'met' if met else 'NOT met'} by {fast}; a forward at this CPU's fp32 peak takes {floor['fp32']:.1f} ms"
          + (f", at its bf16 peak {floor['bf16']:.1f} ms" if "bf16" in floor else " (no native bf16)"))  # fmt: skip
    RESULTS.mkdir(exist_ok=True)
    out = RESULTS / f"forecast_{preset.name}.json"
    out.write_text(json.dumps({
        "preset": preset.name, "T_p": past, "T_f": future, "gflop_per_forward": gflop,
        "threads": torch.get_num_threads(),
        "cpu": cpu, "bf16_native": bf16_native,
        "checkpoint": str(args.ckpt) if args.ckpt else "random init", "matmul_peak_gflops": peak,
        "forward_at_peak_ms": floor, "latency": results,
        "forecast_error_m": err, "iters": args.iters, "load_average_1min": os.getloadavg()[0],
    }, indent=2))  # fmt: skip
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
