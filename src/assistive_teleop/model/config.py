"""The forecaster's architecture as one typed, validated dataclass (the paper's numbers are the defaults)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

from assistive_teleop import spec
from assistive_teleop.errors import CheckpointError, ConfigError

__all__ = ["ModelConfig"]

# Fields added after checkpoints were shipped, with the value that reproduces the older models exactly.
_ADDED_LATER: dict[str, Any] = {
    "condition_on_actor": False,
    "residual_objects": False,
    "use_offset_embedding": False,
    "object_pointer": False,
    "pointer_in_object_frame": False,
    "residual_ee": False,
    "residual_ee_decay": 0.9,
    "residual_ee_ramp": 0,
    "past_actions": True,
}


@dataclass(frozen=True)
class ModelConfig:
    """Shape of the forecasting transformer (paper §3; docs/DESIGN.md "Model" and "Positional token").

    The position token quantises the cumulative corner distance n_t (metres of travel summed over the 8 corners
    of the end-effector box, from the episode's first step) into ``position_resolution``-metre bins: 0.05 m of
    summed corner travel is about 6 mm of pure translation of the end effector. Tokens 0 .. num_position_tokens - 1
    are distances (the last one absorbs everything beyond ~51 m); token ``num_position_tokens`` is reserved for
    masked future steps, whose distance is unknown.
    """

    n_layer: int = 6
    n_head: int = 8
    n_embd: int = 256  # width of the transformer; state and action embeddings are n_embd // 2 each
    block_size: int = 400  # T_s: tokens (time steps) per window; also the size of the index embedding
    dropout: float = 0.0
    causal: bool = True  # GPT-style attention; False attends both ways (BERT-style)
    use_position_token: bool = True  # ablation switch: the paper's n_t embedding
    use_index_embedding: bool = True  # ablation switch: learned index-in-window embedding
    position_resolution: float = 0.05  # metres of summed corner travel per token
    num_position_tokens: int = 1024
    mlp_ratio: int = 4
    # Beyond the paper: masked future steps also carry who acts there (robot or expert, a learned embedding,
    # zero at initialisation), so that assisted episodes can teach what the expert does without blurring it
    # with the robot's own steps; a forecast always asks for the expert. results/cpu/continual/README.md.
    condition_on_actor: bool = False
    # Beyond the paper: the object slots are predicted as a change from the last observed step (its value
    # plus std * output) rather than from the dataset mean. A forecast's first step should be close to the
    # step just seen; results/cpu/clock_stack/ measured the plain model 18-47 mm off there.
    residual_objects: bool = False
    # Beyond the paper: every step also carries its offset from the forecast point, t - T_p (a learned
    # embedding, zero at initialisation, so a model gaining it keeps its function). Without it a masked step
    # can tell how far ahead it lies only by finding the last observed step through attention. Measured on
    # stack (results/cpu/object_pointer/): auto 0.46 against 0.28 for the same fine-tuning without it (about
    # two standard errors apart), and the first forecast step is as far off as before (68 against 45-65 mm).
    use_offset_embedding: bool = False
    # Beyond the paper: the end-effector positions of the forecast (state and action target) can point at an
    # object. Per step a learned gate in (-1, 1) moves the free prediction towards a softmax mix of the present
    # objects' last observed positions, each plus a learned offset. The plain models move their forecast grasp
    # only ~0.65 cm per cm the block moves (results/cpu/object_pointer/), and so close ~3 cm short of it; at
    # gate 1 the forecast moves 1:1 with the object. Starts as an exact no-op (gate 0).
    object_pointer: bool = False
    # With the object pointer: each object's learned offset is expressed in that object's own frame (rotated by
    # its last observed orientation) rather than in the window frame, so that a grasp point or an approach
    # direction that is fixed on the object turns with it (the drinking mug's side opposite its straw, the
    # nut's handle). With zero offsets it is the same function as the window-frame pointer.
    pointer_in_object_frame: bool = False
    # Beyond the paper: the forecast's end-effector positions (state and action target) are predicted as a change
    # from the last observed step's, carried on at its velocity: future step k is x_last + g(k) (x_last -
    # x_prev) + std * output, with g(k) = sum_{i=1..k} d^i for d = ``residual_ee_decay`` (1: constant velocity;
    # 0: the last position). Otherwise a position is the dataset's mean + std * output, where the std is set
    # by the far future's spread (12-22 cm), so the 10 steps a rollout executes need outputs exact to a few
    # hundredths: the plain models forecast those steps worse than carrying on at the last velocity does (stack:
    # 20-22 against 12 mm; results/cpu/residual_ee/). d = 0.9 is untuned.
    # Measured there: with a ramp of 20 it halves that error, and the models then succeed alone far less often.
    # With ``residual_ee_ramp`` R > 0 the change is scaled by min(1, k / R): the first steps after the last
    # observed one, which carrying on already forecasts to about a centimetre, get corrections R times finer
    # for the same output.
    residual_ee: bool = False
    residual_ee_decay: float = 0.9
    residual_ee_ramp: int = 0
    # Ablation beyond the paper: False reads only the observed steps' states, not their actions (zeros instead).
    # At rollout the past actions are the model's own earlier forecast, so a model that reads them can carry a
    # wrong first plan on; without them each forecast starts again from what the simulator shows.
    past_actions: bool = True
    state_dim: int = spec.STATE_DIM
    action_dim: int = spec.ACTION_DIM

    def __post_init__(self) -> None:
        positive = ("n_layer", "n_head", "n_embd", "block_size", "num_position_tokens", "mlp_ratio")
        for name in positive:
            if getattr(self, name) <= 0:
                raise ConfigError(f"ModelConfig.{name} must be positive, got {getattr(self, name)}")
        if self.n_embd % 2:
            raise ConfigError(f"ModelConfig.n_embd must be even (state ⊕ action halves), got {self.n_embd}")
        if self.n_embd % self.n_head:
            raise ConfigError(f"ModelConfig.n_embd={self.n_embd} is not divisible by n_head={self.n_head}")
        if not 0.0 <= self.dropout < 1.0:
            raise ConfigError(f"ModelConfig.dropout must be in [0, 1), got {self.dropout}")
        if self.position_resolution <= 0:
            raise ConfigError(f"ModelConfig.position_resolution must be positive, got {self.position_resolution}")
        if (self.state_dim, self.action_dim) != (spec.STATE_DIM, spec.ACTION_DIM):
            raise ConfigError(
                f"ModelConfig state/action dims ({self.state_dim}, {self.action_dim}) do not match spec.py "
                f"({spec.STATE_DIM}, {spec.ACTION_DIM})"
            )
        if not 0.0 <= self.residual_ee_decay <= 1.0:
            raise ConfigError(f"ModelConfig.residual_ee_decay must be in [0, 1], got {self.residual_ee_decay}")
        if self.residual_ee_ramp < 0:
            raise ConfigError(f"ModelConfig.residual_ee_ramp must be >= 0 steps (0: none), got {self.residual_ee_ramp}")
        if self.residual_ee_ramp and not self.residual_ee:
            raise ConfigError("ModelConfig.residual_ee_ramp scales the change of residual_ee, which is off")
        if self.pointer_in_object_frame and not self.object_pointer:
            raise ConfigError("ModelConfig.pointer_in_object_frame needs object_pointer=True")

    @property
    def masked_token(self) -> int:
        """The reserved position token of masked (future) steps."""
        return self.num_position_tokens

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ModelConfig:
        """Rebuild from ``to_dict`` output; a missing or unknown field raises CheckpointError naming it."""
        names = {f.name for f in fields(cls)}
        d = {**_ADDED_LATER, **d}
        missing = sorted(names - d.keys())
        unknown = sorted(d.keys() - names)
        if missing:
            raise CheckpointError(f"model config is missing field(s) {missing}; the checkpoint is incomplete")
        if unknown:
            raise CheckpointError(f"model config has unknown field(s) {unknown}; written by another version?")
        try:
            return cls(**d)
        except (ConfigError, TypeError) as e:
            raise CheckpointError(f"model config in checkpoint is invalid: {e}") from e
