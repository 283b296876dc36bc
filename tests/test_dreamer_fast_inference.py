"""The traced acting step is bit-identical to the world model and actor modules; the ONNX
backend and export agree with it to 1e-4."""

from __future__ import annotations

import numpy as np
import onnxruntime as ort
import pytest
import torch
from airhockey_policy.dreamer.agent import DreamerAgent
from airhockey_policy.dreamer.config import DreamerConfig
from airhockey_policy.dreamer.distributions import mode_onehot
from airhockey_policy.dreamer.inference import STEP_INPUTS, Policy
from dreamer_fixtures import (
    ACT,
    OBS,
    one_torch_thread,  # noqa: F401 (autouse fixture)
    tiny_config,
)

STEPS, N_ENVS = 50, 2
CONFIGS = {
    "tiny": tiny_config(),
    # The optional layers of the RSSM (extra block layers, posterior MLP) and no unimix.
    "deep_no_unimix": tiny_config(dyn_layers=2, obs_layers=2, unimix=0.0),
}


def _agent(cfg: DreamerConfig) -> DreamerAgent:
    agent = DreamerAgent(cfg, OBS, ACT, seed=11)
    with torch.no_grad():  # a non-trivial actor output so actions depend on the state
        agent.actor.net.out.weight.normal_(0.0, 1.0)
    return agent


class ModuleReference:
    """Policy.act written with the world model and actor modules, drawing the same noise."""

    def __init__(self, agent: DreamerAgent, n_envs: int, seed: int, deterministic: bool) -> None:
        cfg = agent.config
        self.agent, self.n, self.det = agent, n_envs, deterministic
        self.generator = torch.Generator().manual_seed(seed)
        self.deter = torch.zeros(n_envs, cfg.deter)
        self.stoch = torch.zeros(n_envs, cfg.stoch_flat)
        self.action = torch.zeros(n_envs, ACT)
        self.latent_shape = (n_envs, cfg.stoch, cfg.classes)

    @torch.inference_mode()
    def act(self, obs: np.ndarray, first: np.ndarray) -> np.ndarray:
        wm, rssm = self.agent.wm, self.agent.wm.rssm
        x = torch.from_numpy(np.clip(obs, -1.0, 1.0))
        keep = (~torch.from_numpy(first)).float().unsqueeze(-1)
        u = torch.rand(self.latent_shape, generator=self.generator)
        noise = torch.randn(self.n, ACT, generator=self.generator)
        act_feat = rssm.action_features(self.action * keep)
        self.deter = rssm.core(self.deter * keep, self.stoch * keep, act_feat)
        logp = rssm.post_logprobs(self.deter, rssm.embed_projection(wm.encode(x)))
        if not self.det:
            logp = logp - torch.log(-torch.log(u.clamp_min(1e-20)))
        self.stoch = mode_onehot(logp).reshape(self.n, -1)
        dist = self.agent.actor(torch.cat([self.deter, self.stoch], -1))
        action = dist.mean if self.det else dist.mean + dist.std * noise
        self.action = action.clamp(-1.0, 1.0)
        return self.action.numpy()


def _episode_inputs(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Observations (a few beyond the clip range) and episode starts every ~10 steps."""
    rng = np.random.default_rng(seed)
    obs = rng.uniform(-1.3, 1.3, (STEPS, N_ENVS, OBS)).astype(np.float32)
    first = rng.random((STEPS, N_ENVS)) < 0.1
    first[0] = True
    return obs, first


@pytest.mark.parametrize("name", list(CONFIGS))
@pytest.mark.parametrize("deterministic", [False, True])
def test_when_acting_expect_bit_identical_to_world_model_and_actor_modules(name, deterministic):
    agent = _agent(CONFIGS[name])
    policy = Policy(agent, n_envs=N_ENVS, seed=5, deterministic=deterministic)
    reference = ModuleReference(agent, N_ENVS, 5, deterministic)
    obs, first = _episode_inputs(0)
    for t in range(STEPS):
        got, want = policy.act(obs[t], first[t]), reference.act(obs[t], first[t])
        assert np.array_equal(got, want), f"step {t}: max diff {np.abs(got - want).max()}"
        assert torch.equal(policy.deter, reference.deter)
        assert torch.equal(policy.stoch, reference.stoch)


def test_when_agent_weights_change_expect_torch_policy_to_act_on_the_new_weights():
    agent = _agent(CONFIGS["tiny"])
    policy = Policy(agent, n_envs=1, deterministic=True)
    obs = np.full((1, OBS), 0.3, np.float32)
    before = Policy(agent, n_envs=1, deterministic=True).act(obs)
    with torch.no_grad():
        agent.actor.net.out.bias.add_(0.5)  # what an in-place optimiser step does
    after = Policy(agent, n_envs=1, deterministic=True).act(obs)
    assert not np.array_equal(before, after)
    assert np.array_equal(policy.act(obs), after)


@pytest.mark.parametrize("deterministic", [False, True])
def test_when_onnx_backend_expect_actions_within_1e_4_of_torch_backend(deterministic):
    agent = _agent(CONFIGS["deep_no_unimix"] if deterministic else CONFIGS["tiny"])
    eager = Policy(agent, n_envs=N_ENVS, seed=2, deterministic=deterministic)
    onnx = Policy(agent, n_envs=N_ENVS, seed=2, deterministic=deterministic, backend="onnx")
    obs, first = _episode_inputs(1)
    for t in range(STEPS):
        got, want = onnx.act(obs[t], first[t]), eager.act(obs[t], first[t])
        assert np.allclose(got, want, atol=1e-4), f"step {t}: max diff {np.abs(got - want).max()}"
        assert torch.allclose(onnx.deter, eager.deter, atol=1e-4)
        assert torch.equal(onnx.stoch, eager.stoch)


def test_when_exported_to_onnx_expect_the_file_to_reproduce_the_torch_step(tmp_path):
    agent = _agent(CONFIGS["tiny"])
    policy = Policy(agent, n_envs=2, seed=0)
    path = tmp_path / "policy.onnx"
    policy.export_onnx(path)
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == list(STEP_INPUTS)
    cfg, g = agent.config, torch.Generator().manual_seed(0)
    args = (
        torch.rand(2, OBS, generator=g) * 2 - 1,
        torch.randn(2, cfg.deter, generator=g),
        mode_onehot(torch.randn(2, cfg.stoch, cfg.classes, generator=g)).reshape(2, -1),
        torch.rand(2, ACT, generator=g) * 2 - 1,
        torch.tensor([[1.0], [0.0]]),
        torch.rand(2, cfg.stoch, cfg.classes, generator=g),
        torch.randn(2, ACT, generator=g),
    )
    got = session.run(None, {n: a.numpy() for n, a in zip(STEP_INPUTS, args, strict=True)})
    with torch.no_grad():
        want = policy.step_module(*args)
    for g_out, w_out in zip(got, want, strict=True):
        assert np.allclose(g_out, w_out.numpy(), atol=1e-4)
    Policy(agent, n_envs=2, deterministic=True).export_onnx(path)  # replaces the file
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == list(STEP_INPUTS[:5])  # no noise inputs


@pytest.mark.parametrize("backend", ["torch", "onnx"])
def test_when_policy_is_built_expect_the_global_torch_rng_untouched(backend):
    agent = _agent(CONFIGS["tiny"])
    torch.manual_seed(123)
    Policy(agent, n_envs=2, backend=backend)
    after_build = torch.rand(4)
    torch.manual_seed(123)
    assert torch.equal(after_build, torch.rand(4))  # callers' random streams stay as they were


def test_when_backend_is_unknown_or_onnx_is_compiled_expect_clear_error():
    agent = _agent(CONFIGS["tiny"])
    with pytest.raises(ValueError, match="backend must be one of"):
        Policy(agent, backend="tensorrt")
    with pytest.raises(ValueError, match="onnx backend"):
        Policy(agent, backend="onnx", compile=True)
