"""Training config: presets, --set overrides and the saved full config."""

from __future__ import annotations

from pathlib import Path

import pytest
from airhockey_sim_bridge.sim.noise import NoiseConfig as SimNoiseConfig
from airhockey_training.config import NoiseConfig, apply_overrides, load_config, save_config
from airhockey_training.noise import sim_noise
from airhockey_training.presets import make_preset

RECORDS = Path(__file__).resolve().parents[1] / "experiments" / "records"


def test_when_paper_preset_expect_the_papers_setup():
    cfg = make_preset("paper")
    assert cfg.dreamer_size == "size12m" and cfg.workers == 10
    d = cfg.dreamer
    assert (d["train_ratio"], d["batch_size"], d["batch_length"]) == (512.0, 32, 64)
    assert d["imag_horizon"] == 50 and d["replay_capacity"] == 10_000_000
    assert cfg.selfplay.capacity == 25 and cfg.selfplay.snapshot_every_episodes == 1000


def test_when_overrides_are_given_expect_typed_nested_values():
    cfg = apply_overrides(
        make_preset("cpu"),
        ["total_steps=1e6", "dreamer.imag_horizon=50", "selfplay.enabled=false", "seed=7"],
    )
    assert cfg.total_steps == 1_000_000 and isinstance(cfg.total_steps, int)
    assert cfg.dreamer["imag_horizon"] == 50
    assert cfg.selfplay.enabled is False and cfg.seed == 7


@pytest.mark.parametrize(
    "bad", ["nosuchfield=1", "selfplay.nosuch=1", "total_steps", "total_steps=1.5", "seed.x=1"]
)
def test_when_override_is_bad_expect_clear_error(bad):
    with pytest.raises(ValueError, match="override"):
        apply_overrides(make_preset("cpu"), [bad])


def test_when_unknown_dreamer_field_expect_validation_error():
    cfg = apply_overrides(make_preset("cpu"), ["dreamer.not_a_field=3"])
    with pytest.raises(ValueError, match="unknown DreamerConfig"):
        cfg.validate()


def test_when_a_dreamer_field_not_in_the_preset_is_set_in_exponent_form_expect_a_float():
    # the cpu preset does not name actent: no old value to read the type from, and YAML 1.1
    # reads "1e-4" (no dot) as a string
    cfg = apply_overrides(make_preset("cpu"), ["dreamer.actent=1e-4", "dreamer.lr=4E-5"])
    assert cfg.dreamer["actent"] == 1e-4 and isinstance(cfg.dreamer["actent"], float)
    assert cfg.dreamer["lr"] == 4e-5
    cfg.validate()


def test_when_a_dreamer_field_has_the_wrong_type_expect_an_error_naming_it():
    cfg = apply_overrides(make_preset("cpu"), ["dreamer.actent=small"])
    with pytest.raises(ValueError, match=r"DreamerConfig\.actent must be float, got 'small'"):
        cfg.validate()
    cfg = apply_overrides(make_preset("cpu"), ["dreamer.bins=255.5"])
    with pytest.raises(ValueError, match=r"DreamerConfig\.bins must be int"):
        cfg.validate()
    cfg = apply_overrides(make_preset("cpu"), ["dreamer.compile=1"])
    with pytest.raises(ValueError, match=r"DreamerConfig\.compile must be bool"):
        cfg.validate()


def test_when_a_saved_dreamer_config_holds_a_float_as_text_expect_it_read_as_the_number():
    from airhockey_policy.dreamer.config import DreamerConfig

    saved = {**DreamerConfig().to_dict(), "actent": "1e-4"}
    assert DreamerConfig.from_dict(saved).actent == 1e-4
    with pytest.raises(ValueError, match=r"DreamerConfig\.actent must be float"):
        DreamerConfig.from_dict({**saved, "actent": "small"})


def test_when_demo_planner_is_overridden_expect_planner_fields_checked():
    cfg = apply_overrides(make_preset("cpu"), ["demo_planner.line_up_tolerance=0.05"])
    cfg.validate()
    assert cfg.demo_planner == {"line_up_tolerance": 0.05, "line_up_speed": 0.5}
    bad = apply_overrides(make_preset("cpu"), ["demo_planner.no_such_knob=1"])
    with pytest.raises(ValueError, match=r"unknown PlannerConfig fields \['no_such_knob'\]"):
        bad.validate()


def test_when_cpu_preset_is_made_expect_a_line_up_the_clone_can_reach():
    from airhockey_policy.baseline.planner import PlannerConfig

    demo = make_preset("cpu").demo_planner
    assert demo["line_up_tolerance"] > 10 * PlannerConfig().line_up_tolerance
    assert demo["line_up_speed"] > PlannerConfig().line_up_speed


def test_when_config_is_saved_expect_identical_after_load(tmp_path):
    overrides = ["noise.sim.puck_position_std=0.003", "noise.sim.latency_steps=[1, 2]"]
    cfg = apply_overrides(make_preset("cpu"), [*overrides, "strategy=defensive"])
    save_config(cfg, tmp_path / "config.yaml")
    assert load_config(tmp_path / "config.yaml") == cfg
    assert cfg.noise.sim.latency_steps == (1, 2)


def test_when_learner_noise_is_on_or_off_expect_the_papers_sim_noise_or_none():
    assert sim_noise(NoiseConfig()) == SimNoiseConfig.paper()
    assert sim_noise(NoiseConfig(enabled=False)) == SimNoiseConfig()


@pytest.mark.parametrize(
    "record", sorted(RECORDS.glob("*/*/config.yaml")), ids=lambda path: path.parent.name
)
def test_when_a_record_is_loaded_flat_or_nested_expect_the_papers_noise(record):
    assert load_config(record).noise == NoiseConfig()  # every record trained with the paper's


# The noise block of a config.yaml as trainers wrote it before `noise.sim` (flat field names).
FLAT_NOISE = """strategy: aggressive
noise:
  enabled: true
  own_mallet_std: 0.0005
  opponent_mallet_std: 0.01
  puck_std: 0.004
  puck_yaw_std: 0.002
  action_std: 0.0005
  tracking_hazard_rate: 1.0e-05
  tracking_hold_steps:
  - 2
  - 5
"""


def test_when_flat_sim_noise_fields_are_set_expect_each_in_its_sim_field(tmp_path):
    (tmp_path / "config.yaml").write_text(FLAT_NOISE)
    sim = load_config(tmp_path / "config.yaml").noise.sim
    assert (sim.puck_position_std, sim.tracking_loss_hazard) == (0.004, 1e-5)
    assert sim.tracking_loss_steps == (2, 5)


def test_when_ray_backend_is_asked_without_ray_expect_clear_message(tmp_path):
    import importlib.util

    from airhockey_training.worker_pools import make_pool

    if importlib.util.find_spec("ray") is not None:
        pytest.skip("Ray is installed here")
    cfg = apply_overrides(make_preset("smoke"), ["backend=ray", "workers=1"])
    with pytest.raises(SystemExit, match="pip install ray"):
        make_pool(cfg, tmp_path)
