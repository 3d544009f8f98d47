"""The open-vocabulary segmenter runs the real CLIPSeg code on a tiny, randomly initialised model
saved to disk (no weights can be downloaded here): prompt in, a depth-valid mask of the view's size out."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from transformers import CLIPSegConfig, CLIPSegForImageSegmentation, CLIPSegProcessor, CLIPTokenizer, ViTImageProcessor

from collabot.perception.camera import CameraIntrinsics, CameraView
from collabot.perception.open_vocab import clipseg_segmenter


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    """A CLIPSeg folder as save_pretrained writes it: a 2-layer model and a BPE vocabulary of a few words."""
    folder = tmp_path_factory.mktemp("clipseg")
    vocab = {"<|startoftext|>": 0, "<|endoftext|>": 1}
    for letter in "abcdefghijklmnopqrstuvwxyz":
        vocab[letter], vocab[letter + "</w>"] = len(vocab), len(vocab) + 1
    merges = []
    for word in ("table", "chair"):
        pieces = [*word[:-1], word[-1] + "</w>"]
        while len(pieces) > 1:
            merges.append(f"{pieces[0]} {pieces[1]}")
            pieces = [pieces[0] + pieces[1], *pieces[2:]]
            vocab.setdefault(pieces[0], len(vocab))
    (folder / "vocab.json").write_text(json.dumps(vocab))
    (folder / "merges.txt").write_text("#version: 0.2\n" + "\n".join(merges) + "\n")
    tokenizer = CLIPTokenizer(str(folder / "vocab.json"), str(folder / "merges.txt"))
    images = ViTImageProcessor(size={"height": 64, "width": 64}, image_mean=[0.5] * 3, image_std=[0.5] * 3)
    small = dict(hidden_size=32, intermediate_size=37, num_hidden_layers=2, num_attention_heads=2)
    config = CLIPSegConfig(
        text_config={**small, "vocab_size": len(vocab), "max_position_embeddings": 16, "bos_token_id": 0,
                     "eos_token_id": 1, "pad_token_id": 1},
        vision_config={**small, "image_size": 64, "patch_size": 16},
        projection_dim=16, reduce_dim=16, extract_layers=[1], decoder_num_attention_heads=2,
        decoder_intermediate_size=32)
    torch.manual_seed(0)
    CLIPSegForImageSegmentation(config).save_pretrained(folder)
    CLIPSegProcessor(image_processor=images, tokenizer=tokenizer).save_pretrained(folder)
    return str(folder)


@pytest.fixture(scope="module")
def view():
    rng = np.random.default_rng(0)
    depth = np.full((60, 80), 2.0)
    depth[:10] = 0.0  # sky: no depth
    return CameraView(0, (rng.random((60, 80, 3)) * 255).astype(np.uint8), depth, np.full((60, 80), -1),
                      np.eye(4), CameraIntrinsics.from_fovy(80, 60, 60.0), 0.0)


def test_the_mask_has_the_view_size_and_only_pixels_with_depth(checkpoint, view):
    mask = clipseg_segmenter(checkpoint)(view, "table")
    assert mask.shape == view.depth.shape and mask.dtype == bool
    assert not mask[:10].any()  # the rows without depth are never the object


def test_a_lower_threshold_keeps_a_superset_and_runs_repeat_exactly(checkpoint, view):
    masks = [clipseg_segmenter(checkpoint, threshold)(view, "chair") for threshold in (0.2, 0.5, 0.8)]
    assert np.all(masks[0] >= masks[1]) and np.all(masks[1] >= masks[2])
    assert masks[0].sum() > masks[2].sum()  # the random model's probabilities are not all on one side
    np.testing.assert_array_equal(masks[1], clipseg_segmenter(checkpoint, 0.5)(view, "chair"))
