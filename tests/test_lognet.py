"""LoGNet: shapes and invariants of the model, Eq. (4), checkpoints, and world-frame inference."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from collabot.errors import ArtifactError, ConfigError
from collabot.geometry.grasp_frame import approach_angle_from_rotation, rotation_from_approach_angle
from collabot.lognet.model import Hypotheses
from collabot.lognet.options import TrainingConfig
from collabot.lognet.runtime import (
    LoGNet,
    LoGNetConfig,
    LoGNetOutput,
    angle_from_vector,
    angle_to_vector,
    load_checkpoint,
    lognet_loss,
    predict_world_grasps,
    save_checkpoint,
)
from collabot.options import validate

TINY = LoGNetConfig(point_dims=(32, 32, 64, 128), head_dims=(64, 32), num_points=256)


def plane_crops(rng: np.random.Generator, count: int, num_points: int) -> dict[str, torch.Tensor]:
    """Strips of a plane whose normal n gives the approach v = −n and whose short side the closing axis.

    n faces the camera (n_z < 0, the camera looking along +z), so v is determined by the crop.
    """
    points, translation, approach, angle = [], [], [], []
    for _ in range(count):
        R = Rotation.random(random_state=rng).as_matrix()
        normal, along, across = R[:, 2] * -np.sign(R[2, 2]), R[:, 0], R[:, 1]
        offset = rng.uniform(-0.02, 0.02)
        a = rng.uniform(-0.08, 0.08, num_points)[:, None]
        b = rng.uniform(-0.02, 0.02, num_points)[:, None]
        points.append(offset * normal + a * along + b * across)
        v = -normal
        gripper = np.stack([v, across, np.cross(v, across)], axis=1)
        _, alpha = approach_angle_from_rotation(gripper)
        translation.append(offset * normal + 0.02 * v)
        approach.append(v)
        angle.append(alpha)
    return {
        "points": torch.tensor(np.array(points), dtype=torch.float32),
        "translation": torch.tensor(np.array(translation), dtype=torch.float32),
        "approach": torch.tensor(np.array(approach), dtype=torch.float32),
        "angle": torch.tensor(np.array(angle), dtype=torch.float32),
    }


def randomise_norms(model: LoGNet, seed: int = 0) -> None:
    """Non-trivial BatchNorm statistics and affine parameters (some negative scales)."""
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for module in model.modules():
            if isinstance(module, torch.nn.BatchNorm1d | torch.nn.LayerNorm):
                module.weight.copy_(torch.rand(module.weight.shape, generator=generator) * 2 - 1)
                module.bias.copy_(torch.rand(module.bias.shape, generator=generator) - 0.5)
            if isinstance(module, torch.nn.BatchNorm1d):
                module.running_mean.copy_(torch.rand(module.running_mean.shape, generator=generator) - 0.5)
                module.running_var.copy_(torch.rand(module.running_var.shape, generator=generator) + 0.5)


def output_of(translation, approach, alpha) -> LoGNetOutput:
    return LoGNetOutput(torch.as_tensor(translation, dtype=torch.float32),
                        torch.as_tensor(approach, dtype=torch.float32),
                        angle_to_vector(torch.as_tensor(alpha, dtype=torch.float32)))


# --------------------------------------------------------------------------------------------- model

@pytest.mark.parametrize("training", [True, False])
def test_default_network_shapes_and_unit_outputs(training):
    torch.manual_seed(0)
    model = LoGNet().train(training)
    output = model(torch.randn(2, 2048, 3) * 0.05)
    assert output.translation.shape == (2, 3) and output.approach.shape == (2, 3)
    assert output.angle_vector.shape == (2, 2) and output.angle.shape == (2,)
    torch.testing.assert_close(output.approach.norm(dim=-1), torch.ones(2))
    torch.testing.assert_close(output.angle_vector.norm(dim=-1), torch.ones(2))
    assert torch.all((output.angle >= 0) & (output.angle < math.pi))


def test_angle_vector_is_pi_symmetric_and_inverts():
    alpha = torch.linspace(0, math.pi, 13)[:-1]
    torch.testing.assert_close(angle_to_vector(alpha), angle_to_vector(alpha + math.pi), atol=1e-5, rtol=0)
    for shifted in (alpha, alpha - math.pi, alpha + 3 * math.pi):
        recovered = angle_from_vector(angle_to_vector(shifted))
        assert torch.all((recovered >= 0) & (recovered < math.pi))
        wrapped = torch.remainder(recovered - alpha + math.pi / 2, math.pi) - math.pi / 2  # α ≡ α + π
        torch.testing.assert_close(wrapped, torch.zeros_like(alpha), atol=1e-5, rtol=0)


def test_gradients_reach_every_parameter():
    torch.manual_seed(0)
    model = LoGNet()
    batch = plane_crops(np.random.default_rng(0), 2, 256)
    loss, _ = lognet_loss(model(batch["points"]), batch["translation"], batch["approach"], batch["angle"])
    loss.backward()
    for name, parameter in model.named_parameters():
        assert parameter.grad is not None, name
        assert torch.isfinite(parameter.grad).all() and parameter.grad.abs().sum() > 0, name


@pytest.mark.parametrize("norm", ["batch", "layer", "none"])
@pytest.mark.parametrize(("count", "chunk"), [(300, 128), (40, 128), (256, 1024)])
def test_fused_eval_path_matches_the_reference(norm, count, chunk):
    torch.manual_seed(1)
    config = LoGNetConfig(point_dims=(16, 32, 64), head_dims=(16,), point_norm=norm)
    model = LoGNet(config, chunk_points=chunk)
    randomise_norms(model)
    model.eval()
    x = torch.randn(5, count, 3)
    with torch.no_grad():
        torch.testing.assert_close(model._feature_fused(x), model._feature_reference(x), atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("norm", ["batch", "layer"])
def test_crops_of_distinct_points_give_the_outputs_of_the_padded_crops(norm):
    """forward_sets on a crop's distinct points = forward on the crop padded with repeats to N."""
    torch.manual_seed(2)
    model = LoGNet(LoGNetConfig(point_dims=(16, 32, 64), head_dims=(16,), point_norm=norm, hypotheses=3),
                   chunk_points=64)
    randomise_norms(model)
    model.eval()
    rng = np.random.default_rng(0)
    distinct = [torch.randn(n, 3) * 0.05 for n in (7, 100, 256)]
    padded = torch.stack([c[torch.from_numpy(np.r_[np.arange(len(c)), rng.integers(0, len(c), 256 - len(c))])]
                          for c in distinct])
    with torch.no_grad():
        sets, batch = model.forward_sets(distinct), model(padded)
    for field in ("translation", "approach", "angle_vector", "logits"):
        torch.testing.assert_close(getattr(sets.hypotheses, field), getattr(batch.hypotheses, field), atol=1e-5,
                                   rtol=1e-5)
    with pytest.raises(RuntimeError, match="eval"):
        model.train().forward_sets(distinct)


@pytest.mark.parametrize("norm", ["batch", "none"])
def test_training_path_matches_the_reference_in_values_gradients_and_running_stats(norm):
    torch.manual_seed(2)
    config = LoGNetConfig(point_dims=(16, 32, 64), head_dims=(16,), point_norm=norm)
    model = LoGNet(config, chunk_points=100)
    randomise_norms(model)
    twin = copy.deepcopy(model)
    x = torch.randn(3, 250, 3)
    x[:, 200:] = x[:, :50]  # repeated points, as resampled small crops have: ties in the max
    got, expected = model._feature_train(x), twin._feature_reference(x)
    torch.testing.assert_close(got, expected, atol=1e-4, rtol=1e-4)
    weights = torch.randn_like(expected)
    got_grads = torch.autograd.grad((got * weights).sum(), list(model.parameters()), allow_unused=True)
    expected_grads = torch.autograd.grad((expected * weights).sum(), list(twin.parameters()), allow_unused=True)
    for (name, _), a, b in zip(model.named_parameters(), got_grads, expected_grads, strict=True):
        if b is None:  # the heads are not part of the backbone
            assert a is None, name
            continue
        torch.testing.assert_close(a, b, atol=1e-4, rtol=1e-3, msg=name)
    for a, b in zip(model.buffers(), twin.buffers(), strict=True):
        torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-4)


@pytest.mark.parametrize(("changes", "field"), [
    ({"point_norm": "group"}, "point_norm"), ({"head_norm": "batchnorm"}, "head_norm"),
    ({"point_dims": ()}, "point_dims"), ({"head_dims": (16, 0)}, "head_dims.1"), ({"num_points": 0}, "num_points"),
    ({"point_scale_m": 0.0}, "point_scale_m"), ({"point_scale_m": math.inf}, "point_scale_m"),
])
def test_config_validation_names_the_field(changes, field):
    with pytest.raises(ValidationError) as error:
        LoGNetConfig(**changes)
    assert ".".join(map(str, error.value.errors()[0]["loc"])) == field


def test_a_training_configs_model_section_sets_the_widths_and_norms_only():
    base = {"kind": "training", "name": "t", "dataset": "d"}
    assert validate(TrainingConfig, base, "t.yaml").model == LoGNetConfig()
    model = validate(TrainingConfig, {**base, "model": {"point_dims": [32, 64], "head_norm": "none"}}, "t.yaml").model
    assert model == LoGNetConfig(point_dims=(32, 64), head_norm="none")
    for key, value in (("num_points", 512), ("point_scale_m", 0.2)):
        with pytest.raises(ConfigError, match=rf"^t\.yaml: model\.{key}: unknown key$"):
            validate(TrainingConfig, {**base, "model": {key: value}}, "t.yaml")
    with pytest.raises(ConfigError, match=r"^t\.yaml: model\.point_norm: "):
        validate(TrainingConfig, {**base, "model": {"point_norm": "group"}}, "t.yaml")


# --------------------------------------------------------------------------------------------- loss

def test_loss_is_zero_for_a_perfect_prediction_and_pi_symmetric():
    batch = plane_crops(np.random.default_rng(2), 4, 8)
    t, v, alpha = batch["translation"], batch["approach"], batch["angle"]
    perfect = output_of(t, v, alpha)
    total, parts = lognet_loss(perfect, t, v, alpha)
    assert abs(float(total)) < 1e-6 and all(abs(float(p)) < 1e-6 for p in parts.values())
    flipped, _ = lognet_loss(perfect, t, v, alpha + math.pi)
    assert abs(float(flipped)) < 1e-6
    wrong = output_of(t + 0.01, v, alpha + 0.3)
    for target_angle in (alpha, alpha + math.pi):
        worse, _ = lognet_loss(wrong, t, v, target_angle)
        assert float(worse) > 1e-3


def test_loss_gradient_is_finite_at_a_perfect_prediction():
    t = torch.tensor([[0.01, 0.0, 0.02]], requires_grad=True)
    v = torch.tensor([[0.0, 0.0, 1.0]])
    output = LoGNetOutput(t, v, angle_to_vector(torch.tensor([0.5])))
    total, _ = lognet_loss(output, t.detach(), v, torch.tensor([0.5]))
    total.backward()
    assert torch.isfinite(t.grad).all()


def test_loss_matches_a_hand_computation():
    v_hat = torch.tensor([[1.0, 2.0, 2.0]]) / 3.0  # ‖v̂ − (0, 0, 1)‖ = √6 / 3
    output = output_of([[0.03, 0.14, 0.0]], v_hat, [math.pi / 3])  # ‖t̂ − t‖ = 0.05
    total, parts = lognet_loss(output, torch.tensor([[0.0, 0.1, 0.0]]), torch.tensor([[0.0, 0.0, 1.0]]),
                               torch.tensor([math.pi / 12]), weights=(1.0, 2.0, 3.0))  # sin²(π/4) = 0.5
    assert float(parts["approach"]) == pytest.approx(math.sqrt(6) / 3, abs=1e-5)
    assert float(parts["translation"]) == pytest.approx(0.05, abs=1e-5)
    assert float(parts["angle"]) == pytest.approx(0.5, abs=1e-5)
    assert float(total) == pytest.approx(math.sqrt(6) / 3 + 2 * 0.05 + 3 * 0.5, abs=1e-5)


def test_a_short_training_run_lowers_the_loss():
    torch.manual_seed(0)
    model = LoGNet(TINY)
    batch = plane_crops(np.random.default_rng(3), 8, TINY.num_points)
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(60):
        loss, _ = lognet_loss(model(batch["points"]), batch["translation"], batch["approach"], batch["angle"])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.25 * losses[0], losses[::10]


# --------------------------------------------------------------------------------------------- checkpoints

def test_checkpoint_round_trip_gives_identical_predictions(tmp_path):
    torch.manual_seed(0)
    model = LoGNet(TINY)
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    batch = plane_crops(np.random.default_rng(4), 4, TINY.num_points)
    loss, _ = lognet_loss(model(batch["points"]), batch["translation"], batch["approach"], batch["angle"])
    loss.backward()
    optimizer.step()
    path = save_checkpoint(tmp_path / "run" / "lognet.pt", model, model.config,
                           {"epoch": 3, "optimizer": optimizer.state_dict(), "note": "toy"})
    assert sorted(p.name for p in path.parent.iterdir()) == ["lognet.pt"]  # no temporary left behind
    loaded, extra = load_checkpoint(path)
    assert loaded.config == TINY and extra["epoch"] == 3 and extra["note"] == "toy"
    torch.optim.Adam(loaded.parameters(), lr=1e-3).load_state_dict(extra["optimizer"])
    model.eval()
    with torch.no_grad():
        expected, got = model(batch["points"]), loaded(batch["points"])
    for name in ("translation", "approach", "angle_vector"):
        torch.testing.assert_close(getattr(got, name), getattr(expected, name), atol=0, rtol=0)


def test_a_corrupted_or_missing_checkpoint_raises_artifact_error(tmp_path):
    path = save_checkpoint(tmp_path / "lognet.pt", LoGNet(TINY), TINY)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ArtifactError, match=r"lognet\.pt"):
        load_checkpoint(path)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"not a checkpoint")
    with pytest.raises(ArtifactError, match=r"garbage\.pt"):
        load_checkpoint(garbage)
    with pytest.raises(ArtifactError, match=r"absent\.pt"):
        load_checkpoint(tmp_path / "absent.pt")
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(2)}, foreign)
    with pytest.raises(ArtifactError, match=r"foreign\.pt"):
        load_checkpoint(foreign)


def test_save_rejects_values_torch_load_cannot_read_safely(tmp_path):
    with pytest.raises(TypeError, match=r"extra\['mean'\]"):
        save_checkpoint(tmp_path / "lognet.pt", LoGNet(TINY), TINY, {"mean": np.zeros(3)})
    assert not any(tmp_path.iterdir())


# --------------------------------------------------------------------------------------------- inference

def constant_model(t_cam: np.ndarray, v_cam: np.ndarray, alpha: float) -> LoGNet:
    """A LoGNet whose heads ignore the crop and output (t, v, α) (zero last weights, biases set)."""
    torch.manual_seed(0)
    model = LoGNet(TINY)
    raw = {"translation_head": np.asarray(t_cam) / TINY.point_scale_m, "approach_head": v_cam,
           "angle_head": [math.cos(2 * alpha), math.sin(2 * alpha)]}
    with torch.no_grad():
        for name, bias in raw.items():
            last = getattr(model, name)[-1]
            last.weight.zero_()
            last.bias.copy_(torch.tensor(bias, dtype=torch.float32))
    return model


def test_predict_world_grasps_maps_camera_predictions_to_world_poses():
    rng = np.random.default_rng(5)
    cloud = rng.uniform(-0.5, 0.5, (4000, 3)) * np.array([1.0, 1.0, 0.05])
    references = np.array([[0.1, 0.0, 0.0], [-0.2, 0.3, 0.01], [3.0, 3.0, 3.0]])  # the last crop is empty
    t_cam, v_cam, alpha = np.array([0.01, 0.02, -0.03]), np.array([1.0, 0.0, 1.0]) / math.sqrt(2), 0.4
    R_world_cam = Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).as_matrix()
    model = constant_model(t_cam, v_cam, alpha).train()
    poses = predict_world_grasps(model, cloud, references, 0.1, 256, rng, T_world_cam=R_world_cam)
    assert model.training  # mode restored
    assert poses.shape == (3, 4, 4) and np.isnan(poses[2]).all()
    R = poses[:2, :3, :3]
    np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), (2, 3, 3)), atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-9)
    expected = R_world_cam @ rotation_from_approach_angle(v_cam, alpha)
    np.testing.assert_allclose(R, np.broadcast_to(expected, (2, 3, 3)), atol=1e-5)
    np.testing.assert_allclose(poses[:2, :3, 3], references[:2] + R_world_cam @ t_cam, atol=1e-6)
    np.testing.assert_array_equal(poses[:2, 3], [[0, 0, 0, 1]] * 2)


def test_predict_world_grasps_is_seeded_and_finite_for_a_random_network():
    torch.manual_seed(0)
    model = LoGNet(TINY)
    torch.manual_seed(0)
    twin = LoGNet(TINY)
    for a, b in zip(model.state_dict().values(), twin.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b, atol=0, rtol=0)
    cloud = np.random.default_rng(6).uniform(-0.3, 0.3, (3000, 3))
    references = np.array([[0.0, 0.0, 0.0], [0.1, -0.1, 0.05], [-0.1, 0.1, 0.0], [0.05, 0.05, -0.05]])
    first = predict_world_grasps(model, cloud, references, 0.1, 256, np.random.default_rng(7))
    second = predict_world_grasps(model, cloud, references, 0.1, 256, np.random.default_rng(7))
    np.testing.assert_array_equal(first, second)
    assert np.isfinite(first).all()
    bf16 = predict_world_grasps(model, cloud, references, 0.1, 256, np.random.default_rng(7), bf16=True)
    assert np.isfinite(bf16).all()


def test_crop_is_the_open_cube_and_too_small_crops_give_nan():
    rng = np.random.default_rng(8)
    inside = rng.uniform(-0.05, 0.05, (63, 3))
    cloud = np.vstack([inside, [[0.1, 0.0, 0.0]]])  # on the cube's face: ‖x − p‖∞ = r is outside
    model = LoGNet(TINY)
    poses = predict_world_grasps(model, cloud, np.zeros((1, 3)), 0.1, 64, rng, min_crop_points=64)
    assert np.isnan(poses).all()
    poses = predict_world_grasps(model, cloud, np.zeros((1, 3)), 0.1, 64, rng, min_crop_points=63)
    assert np.isfinite(poses).all()
    assert np.isnan(predict_world_grasps(model, np.zeros((0, 3)), np.zeros((2, 3)), 0.1, 64, rng)).all()


# --------------------------------------------------------------------------------------------- hypotheses

def test_a_multi_hypothesis_network_predicts_its_best_scored_grasp():
    torch.manual_seed(0)
    model = LoGNet(TINY.model_copy(update={"hypotheses": 4})).eval()
    points = plane_crops(np.random.default_rng(5), 3, TINY.num_points)["points"]
    output = model(points)
    many = output.hypotheses
    assert many.translation.shape == (3, 4, 3) and many.logits.shape == (3, 4)
    best = many.logits.argmax(dim=1)
    torch.testing.assert_close(output.translation, many.translation[torch.arange(3), best])
    torch.testing.assert_close(output.approach.norm(dim=-1), torch.ones(3))
    assert LoGNet(TINY)(points).hypotheses is None  # the paper's network: one grasp, no scores


def test_winner_takes_all_loss_counts_the_nearest_hypothesis_and_scores_it():
    t, v, alpha = torch.zeros(1, 3), torch.tensor([[0.0, 0.0, 1.0]]), torch.tensor([0.2])
    right = (t[0], v[0], angle_to_vector(alpha)[0])
    wrong = (torch.tensor([0.05, 0.0, 0.0]), torch.tensor([1.0, 0.0, 0.0]), angle_to_vector(torch.tensor(1.0)))
    stack = [torch.stack([a, b])[None] for a, b in zip(wrong, right, strict=True)]  # hypothesis 1 is right
    for logits, expect_low in ((torch.tensor([[0.0, 8.0]]), True), (torch.tensor([[8.0, 0.0]]), False)):
        output = LoGNetOutput(stack[0][:, 1], stack[1][:, 1], stack[2][:, 1], Hypotheses(*stack, logits))
        total, parts = lognet_loss(output, t, v, alpha, relax=0.0, score_weight=1.0)
        assert float(parts["approach"]) < 1e-5 and float(parts["translation"]) < 1e-5  # the winner's terms
        assert (float(total) < 0.01) == expect_low  # only the cross-entropy is left, small when it scores the winner
    relaxed, _ = lognet_loss(output, t, v, alpha, relax=0.5, score_weight=0.0)
    assert float(relaxed) > 0.1  # with relax > 0 the losing hypothesis is pulled too


def test_a_multi_hypothesis_checkpoint_round_trips(tmp_path):
    torch.manual_seed(1)
    config = TINY.model_copy(update={"hypotheses": 3})
    model = LoGNet(config).eval()
    points = plane_crops(np.random.default_rng(6), 2, TINY.num_points)["points"]
    loaded, _ = load_checkpoint(save_checkpoint(tmp_path / "m.pt", model, config))
    assert loaded.config.hypotheses == 3
    torch.testing.assert_close(loaded(points).hypotheses.logits, model(points).hypotheses.logits)


def test_rotating_a_crop_about_the_optical_axis_turns_its_grasp_and_keeps_alpha():
    from collabot.lognet.training import rotate_about_optical_axis

    batch = plane_crops(np.random.default_rng(8), 5, 32)
    points, t, v = rotate_about_optical_axis(batch["points"], batch["translation"], batch["approach"],
                                             torch.Generator().manual_seed(0))
    before = rotation_from_approach_angle(batch["approach"].double().numpy(), batch["angle"].double().numpy())
    after = rotation_from_approach_angle(v.double().numpy(), batch["angle"].double().numpy())
    turn = after @ np.swapaxes(before, 1, 2)  # the rotation taking each grasp to its turned one
    np.testing.assert_allclose(turn[:, 2], np.tile([0.0, 0.0, 1.0], (5, 1)), atol=1e-5)  # about z only
    moved = np.einsum("bij,bnj->bni", turn, batch["points"].double().numpy())
    np.testing.assert_allclose(moved, points.double().numpy(), atol=1e-5)  # the crop turned with its grasp
    np.testing.assert_allclose(np.einsum("bij,bj->bi", turn, batch["translation"].double().numpy()),
                               t.double().numpy(), atol=1e-5)
    assert np.abs(turn[:, 0, 1]).max() > 0.1  # not the identity
