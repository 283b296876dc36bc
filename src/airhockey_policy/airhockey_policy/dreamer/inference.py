"""Stateful batched policy for acting: one recurrent state per environment, no autograd.

The acting step is written out flat over the world model's and actor's own parameters (shared,
not copied, so a policy built on a live agent sees its updates) and traced to TorchScript: the
same ATen ops in the same order as WorldModel.encode + RSSM.core/post_logprobs + Actor, hence
bit-identical actions, with the Python and nn.Module dispatch cost of ~150 small ops removed.
At batch 1 what remains is reading ~6 M fp32 weights per step, which is memory-bound on CPU.
An ONNX Runtime backend runs the same step from an exported graph (fused elementwise kernels,
its own GEMV); it agrees with the torch step to ~1e-6, not bit for bit.
"""

from __future__ import annotations

import io
import os
import tempfile
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from .actor_critic import Actor
from .agent import DreamerAgent
from .checkpoint import load_checkpoint
from .world_model import WorldModel

BACKENDS = ("torch", "onnx")
STEP_INPUTS = ("obs", "deter", "stoch", "prev_action", "keep", "latent_u", "action_noise")
STEP_OUTPUTS = ("action", "next_deter", "next_stoch")
ONNX_OPSET = 18


def _norm_act(x: Tensor, scale: Tensor, eps: float) -> Tensor:
    """NormAct (F.rms_norm + SiLU) spelled in the ops that F.rms_norm runs on CPU, so the
    result is bit-identical and the graph exports to ONNX opsets without RMSNormalization."""
    return F.silu(x * torch.rsqrt(x.pow(2).mean(-1, keepdim=True) + eps) * scale)


class PolicyStep(nn.Module):
    """One acting step as a pure function of (obs, state, noise): the unit that is traced,
    compiled or exported. Noise is passed in so that the module holds no RNG. It registers only
    the tensors that acting reads (the agent's own Parameter objects, so training updates are
    seen), which keeps tracing cheap: no decoder, reward, continue or prior modules."""

    def __init__(self, wm: WorldModel, actor: Actor, deterministic: bool) -> None:
        super().__init__()
        cfg, r = wm.cfg, wm.rssm
        self.deterministic = deterministic
        self.eps, self.classes, self.unimix = cfg.norm_eps, cfg.classes, cfg.unimix
        self.minstd, self.maxstd = cfg.minstd, cfg.maxstd
        self.encoder = self._share_mlp("enc", wm.encoder.net)
        for name in ("dynin0", "dynin1", "dynin2"):
            self._share(name, getattr(r, name), getattr(r, f"{name}_norm"))
        self._share("hid_deter", r.hid_deter, r.hid_norm)
        self._share("hid_shared", r.hid_shared)
        self.extra = tuple(self._share(f"extra{i}", *layer) for i, layer in enumerate(r.extra))
        self._share("gru", r.gru)
        self._share("post_deter", r.post_deter, r.post_norm)
        self._share("post_embed", r.post_embed)
        self.post_mlp = self._share_mlp("post_mlp", r.post_mlp.net)
        self._share("post_out", r.post_out)
        self.actor_trunk = self._share_mlp("actor", actor.net.trunk.net)
        self._share("actor_out", actor.net.out)

    def _share(self, name: str, layer: nn.Module, norm: nn.Module | None = None) -> str:
        """Register a Linear/BlockLinear layer's weight and bias, and the scale of the NormAct
        that follows it, as `name`_weight/_bias/_scale (None where absent)."""
        self.register_parameter(f"{name}_weight", layer.weight)
        self.register_parameter(f"{name}_bias", layer.bias)
        self.register_parameter(f"{name}_scale", None if norm is None else norm.scale)
        return name

    def _share_mlp(self, name: str, layers: nn.Sequential) -> tuple[str, ...]:
        """nets.MLP: alternating Linear and NormAct modules."""
        pairs = zip(layers[0::2], layers[1::2], strict=True)
        return tuple(self._share(f"{name}{i}", lin, norm) for i, (lin, norm) in enumerate(pairs))

    def _norm(self, x: Tensor, name: str) -> Tensor:
        return _norm_act(x, getattr(self, f"{name}_scale"), self.eps)

    def _dense(self, x: Tensor, name: str) -> Tensor:
        return F.linear(x, getattr(self, f"{name}_weight"), getattr(self, f"{name}_bias"))

    def _block(self, x: Tensor, name: str) -> Tensor:
        """nets.BlockLinear: one batched matmul over the diagonal blocks."""
        weight, bias = getattr(self, f"{name}_weight"), getattr(self, f"{name}_bias")
        b = x.shape[0]
        y = torch.bmm(x.view(b, weight.shape[0], -1).transpose(0, 1), weight)
        y = y.transpose(0, 1).reshape(b, -1)
        return y if bias is None else y + bias

    def _mlp(self, x: Tensor, names: tuple[str, ...]) -> Tensor:
        for name in names:
            x = self._norm(self._dense(x, name), name)
        return x

    def forward(
        self,
        obs: Tensor,
        deter: Tensor,
        stoch: Tensor,
        prev_action: Tensor,
        keep: Tensor,
        latent_u: Tensor,
        action_noise: Tensor,
    ) -> tuple[Tensor, Tensor, Tensor]:
        """keep (N, 1) is 0 where an episode starts. Returns (action, deter, stoch)."""
        b = obs.shape[0]
        embed = self._mlp(torch.sign(obs) * torch.log1p(torch.abs(obs)), self.encoder)
        # RSSM.core on the reset-masked state; actions are divided by max(1, |a|).
        deter, stoch, action = deter * keep, stoch * keep, prev_action * keep
        action = action / torch.clamp(action.abs(), min=1.0)
        x0 = self._mlp(deter, ("dynin0",))
        x1 = self._mlp(stoch, ("dynin1",))
        x = torch.cat([x0, x1, self._mlp(action, ("dynin2",))], -1)
        hid = self._norm(
            self._block(deter, "hid_deter") + self._dense(x, "hid_shared"), "hid_deter"
        )
        for name in self.extra:
            hid = self._norm(self._block(hid, name), name)
        gates = self._block(hid, "gru").view(b, self.gru_weight.shape[0], 3, -1)
        reset = torch.sigmoid(gates[:, :, 0].reshape(b, -1))
        cand = torch.tanh(reset * gates[:, :, 1].reshape(b, -1))
        update = torch.sigmoid(gates[:, :, 2].reshape(b, -1) - 1.0)
        deter = torch.lerp(deter, cand, update)
        # RSSM.post_logprobs: unimix categorical log-probabilities.
        h = self._dense(deter, "post_deter") + self._dense(embed, "post_embed")
        h = self._mlp(self._norm(h, "post_deter"), self.post_mlp)
        logits = self._dense(h, "post_out").view(b, -1, self.classes)
        probs = torch.softmax(logits, -1)
        if self.unimix > 0:
            probs = (1.0 - self.unimix) * probs + self.unimix / self.classes
        logp = torch.log(probs)
        if not self.deterministic:  # Gumbel-max sample; otherwise the mode
            logp = logp + -torch.log(-torch.log(latent_u.clamp_min(1e-20)))
        stoch = F.one_hot(logp.argmax(-1), self.classes).to(logp.dtype).reshape(b, -1)
        # Actor: BoundedNormal(tanh mean, std in [minstd, maxstd]) on feat = [deter, stoch].
        h = self._mlp(torch.cat([deter, stoch], -1), self.actor_trunk)
        mean, std = self._dense(h, "actor_out").chunk(2, -1)
        action = torch.tanh(mean)
        if not self.deterministic:
            std = (self.maxstd - self.minstd) * torch.sigmoid(std + 2.0) + self.minstd
            action = action + std * action_noise
        return action.clamp(-1.0, 1.0), deter, stoch


class _TracedStep:
    """The traced step run by the plain TorchScript interpreter: the profiling executor's
    optimisation passes cost ~30 ms over the first two calls and gained nothing measurable here
    (no CPU fuser; size12m steady 2.81 vs 2.80 ms), and workers rebuild policies often."""

    def __init__(self, module: torch.jit.ScriptModule) -> None:
        self.module = module

    def __call__(self, *args: Tensor) -> tuple[Tensor, ...]:
        with torch.jit.optimized_execution(False):  # thread-local switch
            return self.module(*args)


class _OnnxStep:
    """PolicyStep run by ONNX Runtime from an in-memory export (weights frozen at export)."""

    def __init__(self, model: bytes, threads: int) -> None:
        import onnxruntime as ort

        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        # Spinning helper threads doubled the CPU used at 2 threads for no latency gain (the
        # batch-1 step is memory-bound); they would take cores from the sim and IK nodes.
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
        self.session = ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])
        self.inputs = [i.name for i in self.session.get_inputs()]  # unused inputs are pruned

    def __call__(self, *args: Tensor) -> tuple[Tensor, ...]:
        given = dict(zip(STEP_INPUTS, args, strict=True))
        feed = {name: given[name].numpy() for name in self.inputs}
        return tuple(torch.from_numpy(x) for x in self.session.run(list(STEP_OUTPUTS), feed))


class Policy:
    """Acts for `n_envs` environments at once. Observations outside [-obs_clip, obs_clip] are
    clipped and non-finite ones replaced by 0, so bad input never reaches the networks.

    backend "torch" (default) runs the traced step on the agent's live parameters, bit-identical
    to the world model and actor modules; `compile` uses torch.compile instead of tracing.
    backend "onnx" runs an ONNX Runtime session of the step exported at construction (CPU
    only; later changes to the agent's weights are not seen)."""

    def __init__(
        self,
        source: DreamerAgent | str | Path,
        n_envs: int = 1,
        seed: int = 0,
        deterministic: bool = False,
        device: str | torch.device | None = None,
        compile: bool = False,
        obs_clip: float | None = 1.0,
        backend: str = "torch",
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        agent = source if isinstance(source, DreamerAgent) else load_checkpoint(source, device)
        if n_envs < 1:
            raise ValueError("n_envs must be >= 1")
        self.device = agent.device
        if backend == "onnx" and (compile or self.device.type != "cpu"):
            raise ValueError("the onnx backend runs on the CPU and cannot be combined with compile")
        self.obs_dim, self.act_dim, self.n_envs = agent.obs_dim, agent.act_dim, n_envs
        cfg = self.config = agent.config
        self._latent_shape = (n_envs, cfg.stoch, cfg.classes)
        self.obs_clip = obs_clip
        self.deterministic = deterministic
        self.backend = backend
        self.step_module = PolicyStep(agent.wm, agent.actor, deterministic).eval()
        self._step: Any
        if compile:
            self._step = torch.compile(self.step_module, dynamic=False)
        elif backend == "onnx":
            self._step = _OnnxStep(self._onnx_bytes(), torch.get_num_threads())
        else:
            self._step = _TracedStep(self._trace())
        self.generator = torch.Generator(self.device).manual_seed(seed)
        self.deter = torch.zeros(n_envs, cfg.deter, device=self.device)
        self.stoch = torch.zeros(n_envs, cfg.stoch_flat, device=self.device)
        self.prev_action = torch.zeros(n_envs, self.act_dim, device=self.device)
        self.needs_reset = np.ones(n_envs, bool)
        self.bad_inputs = 0

    def _example(self) -> tuple[Tensor, ...]:
        """Step inputs of the right shapes (batch n_envs) for tracing and export."""
        cfg, n, dev = self.config, self.n_envs, self.device
        return (
            torch.zeros(n, self.obs_dim, device=dev),
            torch.zeros(n, cfg.deter, device=dev),
            torch.zeros(n, cfg.stoch_flat, device=dev),
            torch.zeros(n, self.act_dim, device=dev),
            torch.ones(n, 1, device=dev),
            torch.full(self._latent_shape, 0.5, device=dev),  # no draw from the global RNG
            torch.zeros(n, self.act_dim, device=dev),
        )

    def _trace(self) -> torch.jit.ScriptModule:
        """TorchScript trace; it shares the module's parameters (no copies)."""
        with torch.inference_mode(False), torch.no_grad(), warnings.catch_warnings():
            # torch.jit is deprecated but still the lowest-overhead eager runtime on CPU.
            warnings.simplefilter("ignore", DeprecationWarning)
            return torch.jit.trace(self.step_module, self._example(), check_trace=False)

    def _onnx_bytes(self) -> bytes:
        buffer = io.BytesIO()
        with torch.inference_mode(False), torch.no_grad(), warnings.catch_warnings():
            # torch.onnx's TorchScript-based exporter (no onnxscript needed) warns that it is
            # deprecated in favour of the torch.export-based one.
            warnings.simplefilter("ignore", (DeprecationWarning, FutureWarning, UserWarning))
            torch.onnx.export(
                self.step_module,
                self._example(),
                buffer,
                dynamo=False,
                input_names=list(STEP_INPUTS),
                output_names=list(STEP_OUTPUTS),
                opset_version=ONNX_OPSET,
            )
        return buffer.getvalue()

    def reset(self, env_ids: Sequence[int] | np.ndarray | None = None) -> None:
        """Forget the recurrent state of these environments (all when None) at the next act."""
        if env_ids is None:
            self.needs_reset[:] = True
        else:
            self.needs_reset[np.asarray(env_ids, np.int64)] = True

    def _clean(self, obs: np.ndarray) -> Tensor:
        obs = np.asarray(obs, np.float32)
        if obs.shape != (self.n_envs, self.obs_dim):
            want = (self.n_envs, self.obs_dim)
            raise ValueError(f"obs must have shape {want}, got {obs.shape}")
        if not np.isfinite(obs).all():
            self.bad_inputs += 1
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
        if self.obs_clip is not None:
            obs = np.clip(obs, -self.obs_clip, self.obs_clip)
        return torch.from_numpy(obs).to(self.device)

    @torch.inference_mode()
    def act(self, obs: np.ndarray, is_first: np.ndarray | None = None) -> np.ndarray:
        """Actions (n_envs, act_dim) in [-1, 1]; is_first marks environments whose episode
        starts with this observation."""
        x = self._clean(obs)
        first = self.needs_reset.copy()
        if is_first is not None:
            flags = np.asarray(is_first, bool).reshape(-1)
            if flags.shape != (self.n_envs,):
                raise ValueError(f"is_first must have shape ({self.n_envs},), got {flags.shape}")
            first |= flags
        keep = torch.from_numpy((~first).astype(np.float32)[:, None]).to(self.device)
        u = torch.rand(self._latent_shape, generator=self.generator, device=self.device)
        noise = torch.randn(self.n_envs, self.act_dim, generator=self.generator, device=self.device)
        action, self.deter, self.stoch = self._step(
            x, self.deter, self.stoch, self.prev_action, keep, u, noise
        )
        self.prev_action = action
        self.needs_reset[:] = False
        return action.cpu().numpy()

    def export_torchscript(self, path: str | Path) -> None:
        """Trace the step module (batch n_envs) to a TorchScript file for deployment."""
        _atomic_write(Path(path), lambda f: torch.jit.save(self._trace(), f))

    def export_onnx(self, path: str | Path) -> None:
        """The step (batch n_envs) as an ONNX graph: inputs STEP_INPUTS, outputs STEP_OUTPUTS
        (latent_u and action_noise are absent from a deterministic policy's graph)."""
        model = self._onnx_bytes()
        _atomic_write(Path(path), lambda f: f.write(model))


def _atomic_write(path: Path, write: Callable[[IO[bytes]], object]) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
