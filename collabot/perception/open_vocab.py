"""Open-vocabulary segmentation from a checkpoint the user has on disk (CLIPSeg through transformers).

The paper prompts SEEM with the object's name. SEEM's code is not distributed as a package, so
the open-vocabulary slot is filled by CLIPSeg (text-prompted segmentation, Apache-2.0 code via
``transformers``): any CLIPSeg folder saved with ``save_pretrained`` (model and processor, e.g. a
local copy of ``CIDAS/clipseg-rd64-refined``). Nothing is downloaded: a missing folder is a
one-line configuration error naming the field, and loading uses local files only.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from collabot.errors import ConfigError
from collabot.perception.camera import CameraView

CHECKPOINT_FIELD = "stages.perception.open_vocab_checkpoint"


def clipseg_segmenter(checkpoint: str, threshold: float = 0.5) -> Callable[[CameraView, str], np.ndarray]:
    """A segmenter prompted with the category name: pixels whose CLIPSeg probability exceeds
    ``threshold`` and that have depth.

    Raises:
        ConfigError: the folder is missing or holds no model config.
    """
    folder = Path(checkpoint) if checkpoint else None
    if folder is None or not (folder / "config.json").is_file():
        raise ConfigError(f"CLIPSeg checkpoint folder not found at {checkpoint!r} (a save_pretrained folder with "
                          "config.json); copy one there and set its path", field=CHECKPOINT_FIELD)
    import torch
    from transformers import CLIPSegForImageSegmentation, CLIPSegProcessor

    model = CLIPSegForImageSegmentation.from_pretrained(folder, local_files_only=True).eval()
    processor = CLIPSegProcessor.from_pretrained(folder, local_files_only=True)

    def segment(view: CameraView, category: str) -> np.ndarray:
        inputs = processor(text=[category], images=[view.rgb], return_tensors="pt", padding=True)
        with torch.no_grad():
            logits = model(**inputs).logits
        logits = logits.reshape(1, 1, *logits.shape[-2:])  # one prompt, one image: (1, 1, h, w)
        height, width = view.depth.shape
        probability = torch.sigmoid(torch.nn.functional.interpolate(logits, size=(height, width), mode="bilinear",
                                                                    align_corners=False))[0, 0].numpy()
        return (probability > threshold) & (view.depth > 0)

    return segment
