"""Diffusion Policy: the noise schedule and samplers against closed forms, the U-Net's shapes, the
training windows, and a tiny policy that overfits one demonstration (low-dim and image variants)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from pydantic import ValidationError

from collabot.baselines.diffusion_policy import (
    ConditionalUnet1D,
    DiffusionPolicy,
    DiffusionPolicyConfig,
    MinMaxNormalizer,
    NoiseSchedule,
    SequenceDataset,
    load_policy,
    save_policy,
    train,
)
from collabot.baselines.diffusion_policy.configuration import PolicySection
from collabot.errors import ArtifactError, ConfigError
from collabot.options import StrictModel, validate

DEMO_STEPS = 24


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """The suite shares its cores with other jobs; tiny networks gain nothing from more threads."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def demo_path() -> np.ndarray:
    """(25, 2) points of a smooth curve: a half circle in x with a full sine wave in y."""
    theta = np.pi * np.arange(DEMO_STEPS + 1) / DEMO_STEPS
    return np.stack([np.cos(theta), 0.5 * np.sin(2 * theta)], axis=1).astype(np.float32)


def demo_arrays() -> dict[str, np.ndarray]:
    """One 24-step demonstration: the state is the current point, the action the next one."""
    path = demo_path()
    return {"state": path[:-1], "action": path[1:]}


def blob_images(points: np.ndarray, size: int = 32) -> np.ndarray:
    """(S, 1, 3, size, size) uint8 images of a Gaussian blob at each point (x, y in [−1, 1])."""
    grid = np.linspace(-1.0, 1.0, size)
    ys, xs = np.meshgrid(grid, grid, indexing="ij")
    blobs = np.exp(-((xs - points[:, :1, None]) ** 2 + (ys - 2 * points[:, 1:, None]) ** 2) / 0.05)
    return np.repeat((255 * blobs)[:, None, None], 3, axis=2).astype(np.uint8)


def stacked(dataset: SequenceDataset) -> dict[str, torch.Tensor]:
    return {key: torch.stack([dataset[i][key] for i in range(len(dataset))]) for key in dataset.arrays}


def tiny_config(**changes) -> DiffusionPolicyConfig:
    settings = {"action_dim": 2, "lowdim_dim": 2, "down_dims": (32, 64), "diffusion_step_embed_dim": 32}
    return DiffusionPolicyConfig(**{**settings, **changes})


# ------------------------------------------------------------------------------------------ forward process

def test_alpha_bar_follows_the_squared_cosine_and_reaches_noise():
    schedule = NoiseSchedule(100)
    alpha_bar = schedule.alpha_bar.numpy()
    s = 0.008
    f = np.cos((np.arange(101) / 100 + s) / (1 + s) * np.pi / 2) ** 2
    np.testing.assert_allclose(alpha_bar[:-1], f[1:-1] / f[0], rtol=1e-9)  # the last beta is capped
    assert np.all(np.diff(alpha_bar) < 0)
    assert alpha_bar[0] > 0.999 and alpha_bar[-1] < 1e-6
    assert schedule.alpha_bar_at(-1) == 1.0


@pytest.mark.parametrize("t", [0, 20, 50, 80, 99])
def test_add_noise_has_the_closed_form_mean_and_variance(t):
    schedule = NoiseSchedule(100)
    count, x0 = 200_000, 0.7
    noise = torch.randn(count, 1, generator=torch.Generator().manual_seed(t), dtype=torch.float64)
    x_t = schedule.add_noise(torch.full((count, 1), x0, dtype=torch.float64), noise, torch.full((count,), t))
    alpha_bar = schedule.alpha_bar_at(t)
    std_error = math.sqrt((1 - alpha_bar) / count)
    assert abs(float(x_t.mean()) - math.sqrt(alpha_bar) * x0) < 5 * std_error
    assert float(x_t.var()) == pytest.approx(1 - alpha_bar, rel=0.02, abs=1e-9)


# ------------------------------------------------------------------------------------------------- samplers

def two_point_oracle(schedule: NoiseSchedule, m: float):
    """Exact ε(x_t, t) for data ±m with equal weights: E[x_0 | x_t] = m tanh(√ᾱ m x_t / (1 − ᾱ))."""
    def eps(x: torch.Tensor, t: int) -> torch.Tensor:
        alpha_bar = schedule.alpha_bar_at(t)
        mean = m * torch.tanh(math.sqrt(alpha_bar) * m * x / (1 - alpha_bar))
        return (x - math.sqrt(alpha_bar) * mean) / math.sqrt(1 - alpha_bar)

    return eps


SAMPLERS = [("ddpm", 100, False), ("ddpm", 10, False), ("ddim", 10, False), ("ddim", 100, False), ("ddim", 16, True),
            ("ddpm", 100, True)]


@pytest.mark.parametrize(("sampler", "steps", "clip"), SAMPLERS)
def test_samplers_land_on_a_single_point(sampler, steps, clip):
    schedule = NoiseSchedule(100)
    target = torch.tensor([0.3, -0.8, 0.5], dtype=torch.float64)

    def eps(x: torch.Tensor, t: int) -> torch.Tensor:
        alpha_bar = schedule.alpha_bar_at(t)
        return (x - math.sqrt(alpha_bar) * target) / math.sqrt(1 - alpha_bar)

    start = torch.randn(256, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    out = schedule.sample(eps, start, sampler, steps, clip=clip, generator=torch.Generator().manual_seed(1))
    assert float((out - target).abs().max()) < 1e-6


@pytest.mark.parametrize(("sampler", "steps", "clip"), SAMPLERS)
def test_samplers_land_on_a_two_point_mixture_with_its_weights(sampler, steps, clip):
    schedule, m = NoiseSchedule(100), 0.8
    start = torch.randn(4000, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    out = schedule.sample(two_point_oracle(schedule, m), start, sampler, steps, clip=clip,
                          generator=torch.Generator().manual_seed(1))
    assert float((out.abs() - m).abs().max()) < 1e-4
    assert 0.45 < float((out > 0).double().mean()) < 0.55  # 6 standard errors


@pytest.mark.parametrize("steps", [1, 10, 16, 100])
def test_ddim_with_the_true_noise_decodes_its_encoding(steps):
    schedule = NoiseSchedule(100)
    generator = torch.Generator().manual_seed(0)
    x0 = torch.rand(8, 16, 3, generator=generator, dtype=torch.float64) * 2 - 1
    noise = torch.randn(8, 16, 3, generator=generator, dtype=torch.float64)
    encoded = schedule.add_noise(x0, noise, torch.full((8,), 99))
    decoded = schedule.sample(lambda x, t: noise, encoded, "ddim", steps)
    assert float((decoded - x0).abs().max()) < 1e-8


def test_ddpm_step_is_ddim_at_eta_one():
    """Same posterior mean and variance (DDIM paper, η = 1), so the same noise gives the same step."""
    schedule = NoiseSchedule(100)
    generator = torch.Generator().manual_seed(0)
    x_t, eps = torch.randn(2, 64, 2, generator=generator, dtype=torch.float64)
    for t, t_prev in ((99, 88), (50, 49), (10, 0), (5, -1)):
        ddpm = schedule.ddpm_step(eps, x_t, t, t_prev, torch.Generator().manual_seed(t))
        ddim = schedule.ddim_step(eps, x_t, t, t_prev, 1.0, torch.Generator().manual_seed(t))
        torch.testing.assert_close(ddpm, ddim, rtol=1e-9, atol=1e-9)
        deterministic = schedule.ddim_step(eps, x_t, t, t_prev)
        assert torch.equal(ddim, deterministic) == (t_prev < 0)  # the last step adds no noise


# ------------------------------------------------------------------------------------- network, config, data

@pytest.mark.parametrize("horizon", [8, 12, 16])
@pytest.mark.parametrize("dims", [(64, 128, 256), (32, 64)])
def test_unet_keeps_the_sequence_shape(horizon, dims):
    net = ConditionalUnet1D(action_dim=20, obs_feature_dim=30, down_dims=dims, kernel_size=5, step_embed_dim=32)
    sample = torch.randn(3, horizon, 20)
    out = net(sample, torch.tensor([0, 50, 99]), torch.randn(3, 30))
    assert out.shape == sample.shape and torch.isfinite(out).all()


def failed_field(error: pytest.ExceptionInfo[ValidationError]) -> str:
    return ".".join(map(str, error.value.errors()[0]["loc"]))


@pytest.mark.parametrize(("changes", "field", "message"), [
    ({"pred_horizon": 10}, "pred_horizon", "multiple of 4"),
    ({"pred_horizon": 8, "action_horizon": 8}, "action_horizon", "must not exceed pred_horizon"),
    ({"sampler": "euler"}, "sampler", "ddpm"),
    ({"lowdim_dim": 0}, "lowdim_dim", "observes nothing"),
    ({"kernel_size": 4}, "kernel_size", "odd"),
    ({"num_groups": 6}, "down_dims", "num_groups 6"),
    ({"down_dims": (32, 64), "num_groups": 16, "image_channels": (16, 24)}, "image_channels", "num_groups 16"),
    ({"diffusion_step_embed_dim": 33}, "diffusion_step_embed_dim", "even"),
    ({"num_inference_steps": 101}, "num_inference_steps", "num_train_timesteps 100"),
    ({"num_train_timesteps": 1}, "num_train_timesteps", "greater than or equal to 2"),
    ({"down_dims": ()}, "down_dims", "at least 1"),
    ({"image_size": (96, 96, 3)}, "image_size", "at most 2"),
    ({"action_dim": True}, "action_dim", "valid integer"),
    ({"cameras": -1}, "cameras", "greater than or equal to 0"),
    ({"ddim_eta": 1.5}, "ddim_eta", "less than or equal to 1"),
])
def test_config_errors_name_the_field(changes, field, message):
    with pytest.raises(ValidationError, match=message) as error:
        DiffusionPolicyConfig(**{"action_dim": 20, "lowdim_dim": 3, **changes})
    assert failed_field(error) == field


def test_config_takes_a_checkpoints_lists_and_the_tasks_shapes():
    assert DiffusionPolicyConfig(action_dim=20, lowdim_dim=3, pred_horizon=12).obs_feature_dim == 6
    config = DiffusionPolicyConfig(action_dim=20, lowdim_dim=3, down_dims=[32, 64], image_size=[64, 48])
    assert config.down_dims == (32, 64) and config.image_size == (64, 48)  # a checkpoint's lists
    assert DiffusionPolicyConfig(**config.to_dict()) == config
    settings = DiffusionPolicyConfig(pred_horizon=8, action_horizon=4)  # a config file's section: no shapes
    shaped = settings.with_shapes(action_dim=4, lowdim_dim=6)
    assert (shaped.action_dim, shaped.lowdim_dim, shaped.pred_horizon, shaped.cameras) == (4, 6, 8, 0)
    with pytest.raises(ValidationError, match="observes nothing"):
        settings.with_shapes(action_dim=4, lowdim_dim=0)
    with pytest.raises(TypeError, match="sampler"):
        settings.with_shapes(sampler="ddim")
    with pytest.raises(ConfigError, match="action_dim"):
        DiffusionPolicy(settings)


class Section(StrictModel):
    policy: PolicySection = DiffusionPolicyConfig()


def test_a_config_files_policy_section_sets_only_the_settings():
    assert validate(Section, {}, "dp.yaml").policy == DiffusionPolicyConfig()
    section = validate(Section, {"policy": {"down_dims": [32, 64], "sampler": "ddim"}}, "dp.yaml").policy
    assert section.down_dims == (32, 64) and section.sampler == "ddim" and section.action_dim is None
    with pytest.raises(ConfigError, match=r"^dp\.yaml: policy\.action_dim: unknown key$"):
        validate(Section, {"policy": {"action_dim": 20}}, "dp.yaml")
    with pytest.raises(ConfigError, match=r"^dp\.yaml: policy\.clip_sample: unknown key$"):
        validate(Section, {"policy": {"clip_sample": False}}, "dp.yaml")
    with pytest.raises(ConfigError, match=r"^dp\.yaml: policy\.pred_horizon: must be a multiple of 4"):
        validate(Section, {"policy": {"pred_horizon": 10}}, "dp.yaml")


def test_sequence_dataset_pads_windows_by_repeating_the_episode_edges():
    steps = np.arange(12, dtype=np.float32)
    images = np.broadcast_to(np.arange(12, dtype=np.uint8)[:, None, None, None, None], (12, 1, 3, 4, 4))
    dataset = SequenceDataset({"action": steps[:, None], "state": 10 * steps[:, None], "images": images},
                              episode_ends=[5, 12], obs_horizon=2, pred_horizon=4, action_horizon=2)
    # per episode of L steps: starts from −(obs_horizon − 1) to L − pred_horizon + action_horizon − 1
    assert len(dataset) == (5 - 1) + (7 - 1)
    actions = [dataset[i]["action"][:, 0].tolist() for i in range(len(dataset))]
    assert actions[0] == [0, 0, 1, 2]
    assert actions[3] == [2, 3, 4, 4]
    assert actions[4] == [5, 5, 6, 7]
    assert actions[-1] == [9, 10, 11, 11]
    assert all(max(a) < 5 for a in actions[:4]) and all(min(a) >= 5 for a in actions[4:])  # no window crosses
    first = dataset[0]
    assert first["state"][:, 0].tolist() == [0, 0]  # the first observations, obs_horizon of them
    assert first["images"].dtype == torch.uint8 and first["images"].shape == (2, 1, 3, 4, 4)
    assert dataset[9]["state"][:, 0].tolist() == [90, 100]
    with pytest.raises(ValueError, match="episode_ends"):
        SequenceDataset({"action": steps[:, None]}, [5, 11], 2, 4, 2)


def test_min_max_normaliser_maps_the_range_onto_minus_one_one():
    normaliser = MinMaxNormalizer(3)
    data = torch.tensor([[0.0, -2.0, 5.0], [4.0, 2.0, 5.0], [1.0, 0.0, 5.0]])
    normaliser.fit(data)
    normalised = normaliser.normalize(data)
    torch.testing.assert_close(normalised[:, :2].amin(0), torch.tensor([-1.0, -1.0]))
    torch.testing.assert_close(normalised[:, :2].amax(0), torch.tensor([1.0, 1.0]))
    torch.testing.assert_close(normalised[:, 2], torch.zeros(3))  # a constant dimension is centred, not divided by 0
    torch.testing.assert_close(normaliser.unnormalize(normalised), data)
    # whatever a sample holds in a constant dimension maps back onto the constant
    torch.testing.assert_close(normaliser.unnormalize(torch.tensor([[0.0, 0.0, 0.7]]))[0, 2], torch.tensor(5.0))
    assert bool(normaliser.fitted)


# --------------------------------------------------------------------------------------------------- policy

@pytest.fixture(scope="module")
def overfit() -> tuple[DiffusionPolicy, dict[str, torch.Tensor], list[dict[str, float]]]:
    """A tiny policy trained for 300 steps on the 17 windows of one demonstration (each twice per batch)."""
    config = tiny_config()
    windows = stacked(SequenceDataset.from_config(demo_arrays(), [DEMO_STEPS], config))
    torch.manual_seed(0)
    policy = DiffusionPolicy(config)
    twice = {key: value.repeat(2, *([1] * (value.ndim - 1))) for key, value in windows.items()}
    history = train(policy, twice, epochs=300, batch_size=len(twice["action"]), lr=1e-2, warmup_steps=20,
                    ema_decay=0.999, device="cpu", seed=0)
    return policy, windows, history


@pytest.mark.slow
def test_policy_overfits_one_demonstration(overfit):
    policy, windows, history = overfit
    assert len(history) == 300 and history[0]["samples"] == 34
    assert history[-1]["loss"] < 0.1 * history[0]["loss"]
    predicted = policy.predict_action({"state": windows["state"]}, torch.Generator().manual_seed(1))
    expected = windows["action"][:, 1:9]  # from the current step, index obs_horizon − 1
    assert predicted.shape == expected.shape == (17, 8, 2)
    error = (predicted - expected).abs()
    assert float(error.mean()) < 0.05 and float(error.max()) < 0.2  # the demonstration spans [−1, 1]
    untrained = DiffusionPolicy(policy.config)
    untrained.fit_normalizers(demo_arrays()["action"], demo_arrays()["state"])
    baseline = untrained.predict_action({"state": windows["state"]}, torch.Generator().manual_seed(1))
    assert float((baseline - expected).abs().mean()) > 5 * float(error.mean())


@pytest.mark.slow
def test_sampling_is_deterministic_given_the_generator(overfit):
    policy, windows, _ = overfit
    obs = {"state": windows["state"][:4]}
    for sampler, steps in (("ddpm", 100), ("ddim", 10)):
        first = policy.sample_trajectory(obs, torch.Generator().manual_seed(7), sampler, steps)
        again = policy.sample_trajectory(obs, torch.Generator().manual_seed(7), sampler, steps)
        other = policy.sample_trajectory(obs, torch.Generator().manual_seed(8), sampler, steps)
        assert torch.equal(first, again) and not torch.equal(first, other)
        chunk = policy.predict_action(obs, torch.Generator().manual_seed(7), sampler, steps)
        assert torch.equal(chunk, first[:, 1:9])


@pytest.mark.slow
def test_save_load_round_trip_predicts_the_same(overfit, tmp_path):
    policy, windows, _ = overfit
    path = save_policy(tmp_path / "nested" / "policy.pt", policy)
    assert sorted(p.name for p in path.parent.iterdir()) == ["policy.pt"]  # no temporary file left
    loaded = load_policy(path)
    assert loaded.config == policy.config
    obs = {"state": windows["state"][:5].numpy()}  # numpy observations are accepted too
    expected = policy.predict_action(obs, torch.Generator().manual_seed(3))
    torch.testing.assert_close(loaded.predict_action(obs, torch.Generator().manual_seed(3)), expected,
                               rtol=0, atol=0)
    with pytest.raises(ArtifactError, match="not found"):
        load_policy(tmp_path / "missing.pt")


def test_training_is_reproducible_with_the_seed():
    config = tiny_config(down_dims=(16, 32), diffusion_step_embed_dim=16, pred_horizon=8, action_horizon=4)
    dataset = SequenceDataset.from_config(demo_arrays(), [DEMO_STEPS], config)

    def run(seed: int) -> tuple[list[float], torch.Tensor]:
        torch.manual_seed(0)
        policy = DiffusionPolicy(config)
        seen: list[dict[str, float]] = []
        history = train(policy, dataset, epochs=3, batch_size=8, lr=1e-3, warmup_steps=2, device="cpu", seed=seed,
                        callback=seen.append)
        assert seen == history and [r["samples"] for r in history] == [len(dataset)] * 3
        return [record["loss"] for record in history], torch.cat([p.flatten() for p in policy.parameters()])

    losses, weights = run(5)
    losses_again, weights_again = run(5)
    losses_other, _ = run(6)
    assert losses == losses_again and torch.equal(weights, weights_again)
    assert losses != losses_other


def test_image_policy_learns_and_predicts_chunks():
    config = tiny_config(cameras=1, image_size=(32, 32), image_channels=(16, 32), image_feature_dim=16)
    arrays = {**demo_arrays(), "images": blob_images(demo_path()[:-1])}
    dataset = SequenceDataset.from_config(arrays, [DEMO_STEPS], config)
    torch.manual_seed(0)
    policy = DiffusionPolicy(config)
    history = train(policy, dataset, epochs=40, batch_size=len(dataset), lr=1e-2, warmup_steps=5, device="cpu",
                    seed=0)
    first, last = history[0]["loss"], np.mean([record["loss"] for record in history[-5:]])
    assert last < 0.35 * first, (first, last)
    windows = stacked(dataset)
    obs = {"state": windows["state"][:3], "images": windows["images"][:3]}
    chunk = policy.predict_action(obs, torch.Generator().manual_seed(0), "ddim", 10)
    assert chunk.shape == (3, 8, 2) and torch.isfinite(chunk).all()
    with pytest.raises(ValueError, match="images"):
        policy.predict_action({"state": obs["state"], "images": obs["images"][:, :1]})
