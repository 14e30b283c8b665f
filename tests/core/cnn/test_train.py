"""The network, its model files and its training: shapes, round trips, determinism, bad files."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from core.cnn.dataset import load_dataset
from core.cnn.inference import predict, top1_accuracy
from core.cnn.model_io import MODEL_FORMAT, ModelFormatError, load_model, save_model
from core.cnn.network import GraspNet, NetworkConfig, parameter_count
from core.cnn.preprocess import InputConfig
from core.cnn.train import TrainConfig, train

SMALL_INPUT = InputConfig(input_size=64, crop_fraction=1.0)


@pytest.mark.parametrize("head", ["grid", "direct", "dense"])
def test_network_output_shapes(head: str):
    net = GraspNet(NetworkConfig(head=head)).eval()
    out = net(torch.zeros(2, 3, 128, 128))
    assert tuple(out.shape) == {"grid": (2, 7, 8, 8), "direct": (2, 6), "dense": (2, 5, 32, 32)}[head]
    assert parameter_count(net) < 1_000_000


def _fast(head: str = "grid", seed: int = 0, epochs: int = 2) -> TrainConfig:
    return TrainConfig(network=NetworkConfig(head=head, widths=(8, 8, 16, 16), fc_units=32), epochs=epochs,
                       batch_size=8, seed=seed, threads=1, checkpoint_every=1)


@pytest.mark.parametrize("head", ["grid", "direct", "dense"])
def test_training_is_deterministic_with_a_seed(bar_folder: Path, tmp_path: Path, head: str):
    data = load_dataset(bar_folder, SMALL_INPUT)
    a, report_a = train(data, _fast(head), progress=False)
    b, report_b = train(data, _fast(head), progress=False)
    c, _ = train(data, _fast(head, seed=1), progress=False)
    for key, value in a.net.state_dict().items():
        assert torch.equal(value, b.net.state_dict()[key]), key
    assert report_a["loss"] == report_b["loss"]
    assert any(not torch.equal(v, c.net.state_dict()[k]) for k, v in a.net.state_dict().items())


def test_checkpoints_and_model_file_round_trip(bar_folder: Path, tmp_path: Path):
    data = load_dataset(bar_folder, SMALL_INPUT)
    model, report = train(data, _fast(), out=tmp_path / "m.pt", checkpoint_dir=tmp_path / "ckpt", progress=False)
    assert sorted(p.name for p in (tmp_path / "ckpt").iterdir()) == ["epoch_001.pt", "epoch_002.pt"]
    loaded = load_model(tmp_path / "m.pt")
    assert loaded.input == SMALL_INPUT and loaded.head == "grid"
    assert loaded.metrics["rectangle_metric"] == report["rectangle_metric"]
    x = data.inputs[:3]
    for (r1, q1), (r2, q2) in zip(predict(model, x), predict(loaded, x)):
        np.testing.assert_allclose(r1.params(), r2.params(), atol=1e-5)
        np.testing.assert_allclose(q1, q2, atol=1e-6)
    assert load_model(tmp_path / "ckpt" / "epoch_001.pt").train["epoch"] == 1


@pytest.mark.parametrize("head", ["grid", "dense"])
def test_training_learns_the_bars(tmp_path: Path, head: str):
    from tests.core.cnn.conftest import write_bar_folder

    data = load_dataset(write_bar_folder(tmp_path / "bars", 48, seed=3), SMALL_INPUT)
    config = replace(_fast(epochs=30), network=NetworkConfig(head=head, widths=(8, 16, 24, 32)), learning_rate=5e-3)
    model, report = train(data, config, progress=False)
    idx = data.indices("train")
    trained = top1_accuracy([r for r, _ in predict(model, data.inputs[idx])], [data.positives[i] for i in idx])
    untrained_net = GraspNet(config.network).eval()
    from core.cnn.model_io import LoadedModel

    untrained = LoadedModel(untrained_net, SMALL_INPUT)
    before = top1_accuracy([r for r, _ in predict(untrained, data.inputs[idx])], [data.positives[i] for i in idx])
    assert report["loss"][-1] < report["loss"][0]
    # the dense head learns the bars more slowly in 30 epochs (on the generated set too, docs/cnn)
    assert trained >= {"grid": 0.5, "dense": 0.25}[head] and trained > before


def test_model_file_of_another_version_is_refused(tmp_path: Path):
    net = GraspNet(NetworkConfig(widths=(8, 8, 16, 16)))
    path = save_model(tmp_path / "m.pt", net, SMALL_INPUT)
    payload = torch.load(path, weights_only=True)
    payload["format"] = "grasplab.cnn_model/0"
    torch.save(payload, path)
    with pytest.raises(ModelFormatError, match=r"m\.pt: format: expected 'grasplab\.cnn_model/1', got 'grasplab\.cnn_model/0'"):
        load_model(path)
    assert MODEL_FORMAT == "grasplab.cnn_model/1"


def test_broken_or_mismatched_model_files_are_refused(tmp_path: Path):
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(ModelFormatError, match=r"junk\.pt: file: not a readable torch model file"):
        load_model(tmp_path / "junk.pt")
    with pytest.raises(ModelFormatError, match="file: not found"):
        load_model(tmp_path / "missing.pt")
    net = GraspNet(NetworkConfig(widths=(8, 8, 16, 16)))
    path = save_model(tmp_path / "m.pt", net, SMALL_INPUT)
    payload = torch.load(path, weights_only=True)
    payload["network"]["widths"] = [8, 8, 16, 32]
    torch.save(payload, path)
    with pytest.raises(ModelFormatError, match=r"m\.pt: state_dict: does not match the network"):
        load_model(path)


def small_net(head: str, seed: int) -> tuple[NetworkConfig, GraspNet]:
    """A small seeded network in eval mode with non-trivial batch-norm statistics."""
    torch.manual_seed(seed)
    config = NetworkConfig(head=head, widths=(8, 12, 16, 24), fc_units=32)
    net = GraspNet(config)
    with torch.no_grad():
        for module in net.modules():
            if isinstance(module, torch.nn.BatchNorm2d):
                module.running_mean.uniform_(-0.2, 0.2)
                module.running_var.uniform_(0.5, 1.5)
                module.weight.uniform_(0.5, 1.5)
                module.bias.uniform_(-0.2, 0.2)
    return config, net.eval()


@pytest.mark.parametrize("head", ["grid", "direct"])
def test_network_matches_the_naive_numpy_forward(head: str):
    from core.cnn.reference import reference_forward

    config, net = small_net(head, seed=4)
    x = np.random.default_rng(0).random((3, 64, 64), dtype=np.float32)
    with torch.no_grad():
        fast = net(torch.from_numpy(x[None])).numpy()[0]
    state = {k: v.numpy() for k, v in net.state_dict().items()}
    np.testing.assert_allclose(reference_forward(state, config, x), fast, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("head", ["grid", "direct", "dense"])
def test_the_folded_inference_copy_is_the_same_function(head: str):
    from core.cnn.network import inference_copy

    _, net = small_net(head, seed=5)  # its batch-norm statistics make folding matter
    before = {k: v.clone() for k, v in net.state_dict().items()}
    fast = inference_copy(net)
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in fast.modules())
    x = torch.from_numpy(np.random.default_rng(1).random((2, 3, 64, 64), dtype=np.float32))
    with torch.inference_mode():
        expected = net(x).numpy()
        got = fast(x.contiguous(memory_format=torch.channels_last)).numpy()
    np.testing.assert_allclose(got, expected, rtol=1e-4, atol=1e-5)
    assert all(torch.equal(v, net.state_dict()[k]) for k, v in before.items())  # the original is untouched
