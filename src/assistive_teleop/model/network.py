"""The forecasting transformer (paper §3), readable top to bottom: embeddings, GPT blocks, linear decoders.

One token per time step t of a window of T <= block_size steps:

    s_emb = F_s(s_t), a_emb = F_a(a_t), n_emb = F_n(n_t) [+ F_i(t)]           each in R^(n_embd/2)
    x_t   = LN((s_emb + n_emb) ⊕ (a_emb + n_emb))                              in R^n_embd
    y_t   = GPT(x)_t ;  ŝ_t = g_s(y_t), â_t = g_a(y_t)

Inputs of steps that are not observed (t >= T_p) are replaced by zeros (after normalisation) and their position
token by the reserved ``masked_token``, inside ``forward``: nothing the caller passes for future steps can reach
the prediction. States and actions arrive in the window frame (poses relative to the end effector at T_p - 1,
``data.windows``) and un-normalised; the normaliser is a submodule and runs in fp32.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from assistive_teleop import spec
from assistive_teleop.errors import ConfigError
from assistive_teleop.model.config import ModelConfig
from assistive_teleop.model.loss import quat_matrix
from assistive_teleop.model.normalizer import Normalizer

__all__ = ["ForecastTransformer", "carry_on"]


class SelfAttention(nn.Module):
    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.n_head = cfg.n_head
        self.causal = cfg.causal
        self.dropout = cfg.dropout
        self.qkv = nn.Linear(cfg.n_embd, 3 * cfg.n_embd)
        self.proj = nn.Linear(cfg.n_embd, cfg.n_embd)
        self.resid_drop = nn.Dropout(cfg.dropout)

    def forward(self, x: torch.Tensor, query_from: int = 0) -> torch.Tensor:
        """(B, T, C) -> (B, T - query_from, C): the outputs of steps ``query_from`` .. T - 1 (all keys)."""
        B, T, C = x.shape
        q, k, v = self.qkv(x).split(C, dim=2)  # 3 x (B, T, C)
        q = q[:, query_from:]  # (B, Tq, C)
        Tq = T - query_from
        q = q.reshape(B, Tq, self.n_head, C // self.n_head).transpose(1, 2)  # (B, nh, Tq, hs)
        k = k.view(B, T, self.n_head, C // self.n_head).transpose(1, 2)  # (B, nh, T, hs)
        v = v.view(B, T, self.n_head, C // self.n_head).transpose(1, 2)  # (B, nh, T, hs)
        p = self.dropout if self.training else 0.0
        if query_from > 0:  # the queries are the last Tq steps: causal means key j <= query_from + i
            mask = None
            if self.causal:
                mask = torch.ones(Tq, T, dtype=torch.bool, device=x.device).tril(diagonal=query_from)  # (Tq, T)
            y = F.scaled_dot_product_attention(q, k, v, attn_mask=mask, dropout_p=p)  # (B, nh, Tq, hs)
            return self.resid_drop(self.proj(y.transpose(1, 2).reshape(B, Tq, C)))  # (B, Tq, C)
        if q.device.type == "cpu" and q.dtype == torch.bfloat16 and torch.is_grad_enabled():
            # On CPU the bf16 flash-attention forward + backward is about 2x slower than the fp32 one (cpu
            # preset: 62.6 vs 32.9 ms per layer and step, benchmarks/bench_train.py), while its forward alone
            # is 2x faster; so training runs attention in fp32 and inference keeps bf16.
            with torch.autocast("cpu", enabled=False):
                y = F.scaled_dot_product_attention(q.float(), k.float(), v.float(), dropout_p=p, is_causal=self.causal)
            y = y.to(q.dtype)
        else:
            y = F.scaled_dot_product_attention(q, k, v, dropout_p=p, is_causal=self.causal)  # (B, nh, T, hs)
        y = y.transpose(1, 2).contiguous().view(B, T, C)  # (B, T, C)
        return self.resid_drop(self.proj(y))


class MLP(nn.Module):
    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.fc = nn.Linear(cfg.n_embd, cfg.mlp_ratio * cfg.n_embd)
        self.proj = nn.Linear(cfg.mlp_ratio * cfg.n_embd, cfg.n_embd)
        self.drop = nn.Dropout(cfg.dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.drop(self.proj(F.gelu(self.fc(x))))


class Block(nn.Module):
    """Pre-LN transformer block, as GPT-2."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.ln_1 = nn.LayerNorm(cfg.n_embd)
        self.attn = SelfAttention(cfg)
        self.ln_2 = nn.LayerNorm(cfg.n_embd)
        self.mlp = MLP(cfg)

    def forward(self, x: torch.Tensor, query_from: int = 0) -> torch.Tensor:
        """(B, T, C) -> (B, T - query_from, C); steps before ``query_from`` serve only as keys and values."""
        x = x[:, query_from:] + self.attn(self.ln_1(x), query_from)
        return x + self.mlp(self.ln_2(x))


# The object pointer (ModelConfig.object_pointer): per output, a gate, J object logits and J 3-D offsets.
_POINTER_WIDTH = 1 + 4 * spec.NUM_SLOTS
POINTER_OFFSET_SCALE = 0.1  # metres per unit of offset output


def _last_observed(state: torch.Tensor, observed: torch.Tensor, back: int = 0) -> torch.Tensor:
    """(B, D) fp32: each row's ``state`` (B, T, D) at its last observed step, or ``back`` steps before it (clamped
    to the first step; ``observed`` is a prefix)."""
    last = (observed.sum(1) - 1 - back).clamp(min=0)  # (B,)
    return state[torch.arange(state.shape[0], device=state.device), last].float()


class ForecastTransformer(nn.Module):
    """States and actions of T_p observed steps in, states and actions of all T steps out."""

    def __init__(self, cfg: ModelConfig, normalizer: Normalizer | None = None) -> None:
        super().__init__()
        self.cfg = cfg
        half = cfg.n_embd // 2
        self.normalizer = normalizer if normalizer is not None else Normalizer()
        self.state_emb = nn.Linear(cfg.state_dim, half)  # F_s
        self.action_emb = nn.Linear(cfg.action_dim, half)  # F_a
        # F_n: distance tokens plus one reserved token for masked steps; F_i: index in the window.
        self.pos_emb = nn.Embedding(cfg.num_position_tokens + 1, half) if cfg.use_position_token else None
        self.index_emb = nn.Embedding(cfg.block_size, half) if cfg.use_index_embedding else None
        # Who acts at a masked step: 0 robot, 1 expert (a demonstration or a person's intervention).
        self.actor_emb = nn.Embedding(2, half) if cfg.condition_on_actor else None
        # Offset from the forecast point, t - T_p in [-block_size, block_size), stored shifted by block_size.
        self.offset_emb = nn.Embedding(2 * cfg.block_size, half) if cfg.use_offset_embedding else None
        # Object pointer, for the EE state and the action target: 1 + J logits and J offsets (3) each.
        self.pointer = nn.Linear(cfg.n_embd, 2 * _POINTER_WIDTH) if cfg.object_pointer else None
        self.ln_in = nn.LayerNorm(cfg.n_embd)
        self.drop = nn.Dropout(cfg.dropout)
        self.blocks = nn.ModuleList([Block(cfg) for _ in range(cfg.n_layer)])
        self.ln_f = nn.LayerNorm(cfg.n_embd)
        self.state_head = nn.Linear(cfg.n_embd, cfg.state_dim)  # g_s
        self.action_head = nn.Linear(cfg.n_embd, cfg.action_dim)  # g_a
        self.apply(self._init_weights)
        for name, p in self.named_parameters():
            if name.endswith("proj.weight"):  # GPT-2: scale residual projections by depth
                nn.init.normal_(p, mean=0.0, std=0.02 / math.sqrt(2 * cfg.n_layer))
        for emb in (self.actor_emb, self.offset_emb):  # zero: a model gaining one keeps its function at first
            if emb is not None:
                nn.init.zeros_(emb.weight)
        if self.pointer is not None:  # all zero: gate 0, so the free path exactly
            nn.init.zeros_(self.pointer.weight)
            nn.init.zeros_(self.pointer.bias)

    @staticmethod
    def _init_weights(m: nn.Module) -> None:
        if isinstance(m, nn.Linear):
            nn.init.normal_(m.weight, mean=0.0, std=0.02)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.Embedding):
            nn.init.normal_(m.weight, mean=0.0, std=0.02)

    def num_params(self) -> int:
        return sum(p.numel() for p in self.parameters())

    def forward(
        self,
        state: torch.Tensor,
        action: torch.Tensor,
        tokens: torch.Tensor,
        observed: torch.Tensor,
        actor: torch.Tensor | None = None,
        predict_from: int = 0,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Predict every step of the window (from step ``predict_from`` on).

        Args:
            state: (B, T, 36) window-frame states; only steps with ``observed`` are read.
            action: (B, T, 8) window-frame actions; only steps with ``observed`` are read.
            tokens: (B, T) int64 quantised cumulative corner distance; only observed steps are read.
            observed: (B, T) bool, True for the T_p past steps.
            actor: (B, T) int64, who acts at each masked step (0 robot, 1 expert), read only with
                ``cfg.condition_on_actor`` and only on masked steps; None: the expert everywhere (a forecast).
            predict_from: return only steps ``predict_from`` .. T - 1 (a forecast needs just the future). The
                last block then computes those steps' queries and MLP only (the same numbers, less work).

        Returns:
            (B, T', 36) states and (B, T', 8) actions for the T' = T - predict_from last steps, un-normalised
            fp32 in the window frame; the gripper entries (``spec.STATE_GRIPPER``, ``spec.ACTION_GRIPPER``)
            are logits.
        """
        n_steps = state.shape[1]  # T
        if n_steps > self.cfg.block_size:
            raise ConfigError(f"window of {n_steps} steps exceeds the model's block_size {self.cfg.block_size}")
        if not 0 <= predict_from < n_steps:
            raise ConfigError(f"predict_from must be in [0, {n_steps}), got {predict_from}")
        obs = observed.unsqueeze(-1)  # (B, T, 1)
        s = torch.where(obs, self.normalizer.normalize_state(state), 0.0)  # (B, T, 36) fp32
        seen_a = obs if self.cfg.past_actions else torch.zeros_like(obs)  # ModelConfig.past_actions: none read
        a = torch.where(seen_a, self.normalizer.normalize_action(action), 0.0)  # (B, T, 8) fp32
        s_emb = self.state_emb(s)  # (B, T, C/2)
        a_emb = self.action_emb(a)  # (B, T, C/2)
        n_emb = torch.zeros_like(s_emb)  # (B, T, C/2)
        if self.pos_emb is not None:
            tok = torch.where(observed, tokens.clamp(0, self.cfg.num_position_tokens - 1), self.cfg.masked_token)
            n_emb = n_emb + self.pos_emb(tok)  # (B, T, C/2)
        if self.index_emb is not None:
            n_emb = n_emb + self.index_emb(torch.arange(n_steps, device=state.device))  # (T, C/2) broadcast
        if self.offset_emb is not None:  # observed is a prefix: T_p = its count per row
            offset = torch.arange(n_steps, device=state.device) - observed.sum(1, keepdim=True)  # (B, T)
            n_emb = n_emb + self.offset_emb(offset + self.cfg.block_size)  # (B, T, C/2)
        if self.actor_emb is not None:
            who = actor if actor is not None else torch.ones_like(tokens)  # (B, T)
            n_emb = n_emb + torch.where(obs, 0.0, self.actor_emb(who))  # (B, T, C/2), masked steps only
        x = self.drop(self.ln_in(torch.cat([s_emb + n_emb, a_emb + n_emb], dim=-1)))  # (B, T, C)
        for block in self.blocks[:-1]:
            x = block(x)  # (B, T, C)
        x = self.blocks[-1](x, predict_from)  # (B, T', C)
        y = self.ln_f(x)  # (B, T', C)
        state_out = self.normalizer.unnormalize_state(self.state_head(y))  # (B, T', 36) fp32
        seen = _last_observed(state, observed) if self.cfg.residual_objects or self.pointer is not None else None
        if seen is not None and self.cfg.residual_objects:  # objects: the last observed value + std * output
            shift = torch.zeros_like(seen)  # (B, 36)
            shift[:, spec.STATE_OBJECTS] = seen[:, spec.STATE_OBJECTS] - self.normalizer.state_mean[spec.STATE_OBJECTS]
            state_out = state_out + shift[:, None]  # (B, T', 36)
        action_out = self.normalizer.unnormalize_action(self.action_head(y))  # (B, T', 8) fp32
        if self.cfg.residual_ee:  # EE positions: carried on from the last observed step + std * output
            how, nrm = (self.cfg.residual_ee_decay, self.cfg.residual_ee_ramp), self.normalizer
            state_out = carry_on(state_out, state, observed, predict_from, *how, nrm.state_mean)
            action_out = carry_on(action_out, action, observed, predict_from, *how, nrm.action_mean)
        if seen is not None and self.pointer is not None:
            out = self.pointer(y).float()  # (B, T', 2 * W)
            state_out, action_out = _point(out, seen, state_out, action_out, self.cfg.pointer_in_object_frame)
        return state_out, action_out


def carry_on(
    out: torch.Tensor,
    x: torch.Tensor,
    observed: torch.Tensor,
    predict_from: int,
    decay: float,
    ramp: int,
    mean: torch.Tensor,
) -> torch.Tensor:
    """``out`` (B, T', D) with positions ``[..., :3]`` of the future steps moved from the dataset's mean to the
    last observed position of ``x`` (B, T, D) carried on at its last velocity (``ModelConfig.residual_ee``).

    Future step k >= 1 steps after the last observed one (at T_p - 1) gets x_last + g(k) v + s(k) (out - mean),
    v = x_last - x_prev (0 with a single observed step), g(k) = d (1 - d^k) / (1 - d) (k at d = 1), s(k) =
    min(1, k / ramp) (1 at ramp 0). Only observed steps of ``x`` are read; the past's outputs are left as they
    are.
    """
    n_past = observed.sum(1)  # (B,) T_p
    last = _last_observed(x, observed)[:, :3]  # (B, 3)
    prev = _last_observed(x, observed, back=1)[:, :3]  # (B, 3); = last when T_p = 1, so v = 0
    k = (torch.arange(predict_from, x.shape[1], device=x.device)[None] - (n_past[:, None] - 1)).float()  # (B, T')
    gain = k if decay == 1.0 else decay * (1.0 - decay ** k.clamp(min=0.0)) / (1.0 - decay)  # (B, T')
    carried = last[:, None] + gain[..., None] * (last - prev)[:, None]  # (B, T', 3)
    scale = (k / ramp).clamp(max=1.0)[..., None] if ramp > 0 else 1.0  # (B, T', 1)
    pos = torch.where((k >= 1)[..., None], carried + scale * (out[..., :3] - mean[:3]), out[..., :3])  # (B, T', 3)
    return torch.cat([pos, out[..., 3:]], dim=-1)


def pointer_parts(
    out: torch.Tensor, seen: torch.Tensor, in_object_frame: bool
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The pointer's gate (B, T', 2, 1), slot weights (B, T', 2, J) and target positions (B, T', 2, J, 3) in the
    window frame (each object's last observed position + its offset), per output (EE state, action target).

    ``out`` (B, T', 2 * (1 + 4J)) pointer outputs (per output: gate, J logits, J offsets); ``seen`` (B, 36)
    the last observed state, whose object slots are poses in the EE frame at T_p - 1, i.e. in the window
    frame. ``w`` is a softmax over the present slots (zero quaternion: absent); with no object present the gate
    is 0. ``in_object_frame``: offset_j is in object j's frame, rotated into the window frame by its orientation.
    """
    B, T, J = out.shape[0], out.shape[1], spec.NUM_SLOTS
    out = out.view(B, T, 2, _POINTER_WIDTH)
    objects = seen[:, spec.STATE_OBJECTS].view(B, J, spec.POSE_DIM)  # (B, J, 7)
    quat = objects[..., 3:]  # (B, J, 4) xyzw, in the window frame; zero: absent
    present = torch.linalg.vector_norm(quat, dim=-1) > 1e-6  # (B, J)
    gate = torch.tanh(out[..., :1]) * present.any(-1)[:, None, None, None]  # (B, T', 2, 1)
    # Absent slots: a finite -1e9 (not -inf), so that a row without objects stays finite (its gate is 0).
    w = out[..., 1 : 1 + J].masked_fill(~present[:, None, None], -1e9).softmax(-1)  # (B, T', 2, J)
    offsets = POINTER_OFFSET_SCALE * out[..., 1 + J :].reshape(B, T, 2, J, 3)  # (B, T', 2, J, 3) metres
    if in_object_frame:  # rotate each object's offset by that object's orientation
        rot = quat_matrix(F.normalize(quat, dim=-1, eps=1e-8))  # (B, J, 3, 3)
        offsets = torch.einsum("bjkl,btojl->btojk", rot, offsets)  # (B, T', 2, J, 3)
    return gate, w, objects[:, None, None, :, :3] + offsets


def _point(
    out: torch.Tensor, seen: torch.Tensor, state_out: torch.Tensor, action_out: torch.Tensor, in_object_frame: bool
) -> tuple[torch.Tensor, torch.Tensor]:
    """EE positions = free + tanh(gate) * sum_j w_j * (object j's last observed position + offset_j - free)
    (``pointer_parts``). All zero outputs: the free path."""
    gate, w, targets = pointer_parts(out, seen, in_object_frame)
    free = torch.stack([state_out[..., :3], action_out[..., :3]], dim=2)  # (B, T', 2, 3)
    pos = free + gate * (w[..., None] * (targets - free[..., None, :])).sum(-2)  # (B, T', 2, 3)
    state_out = torch.cat([pos[:, :, 0], state_out[..., 3:]], dim=-1)
    action_out = torch.cat([pos[:, :, 1], action_out[..., 3:]], dim=-1)
    return state_out, action_out
