"""A learned instance segmenter behind `bopask.perception.masks.Segmenter`, for tests (no tests here):
torchvision's Mask R-CNN from a local weights file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bopask.errors import InputError
from bopask.perception.masks import MIN_SCORE


class MaskRCNNSegmenter:
    """torchvision Mask R-CNN (ResNet-50 FPN) from a local state-dict file; never downloads weights.

    `categories` names the model's classes (index 0 = background); detections scoring below
    `min_score` (default 0.5) are dropped.
    """

    def __init__(self, weights_path: str | Path, categories: list[str], min_score: float = MIN_SCORE,
                 device: str = "cpu") -> None:
        try:
            import torch
            from torchvision.models.detection import maskrcnn_resnet50_fpn
        except ImportError:
            raise InputError("the Mask R-CNN segmenter needs torch and torchvision "
                             "(pip install torch torchvision)", weights_path) from None
        p = Path(weights_path)
        if not p.is_file():
            raise InputError("Mask R-CNN weights file not found", p)
        self._torch = torch
        self.categories = list(categories)
        self.min_score = min_score
        self.device = device
        model = maskrcnn_resnet50_fpn(weights=None, weights_backbone=None, num_classes=len(self.categories))
        try:
            model.load_state_dict(torch.load(p, map_location=device))
        except (RuntimeError, KeyError, ValueError) as e:
            raise InputError(f"not a Mask R-CNN state dict for {len(self.categories)} classes ({e})", p) from None
        self.model = model.eval().to(device)

    def __call__(self, rgb: np.ndarray) -> list[tuple[np.ndarray, float, str]]:
        torch = self._torch
        x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float().div(255).to(self.device)
        with torch.no_grad():
            out = self.model([x])[0]
        scores = out["scores"].cpu().numpy()
        masks = out["masks"].cpu().numpy()[:, 0] >= 0.5
        labels = out["labels"].cpu().numpy()
        return [(masks[i], float(scores[i]), self.categories[int(labels[i])])
                for i in range(len(scores)) if scores[i] >= self.min_score]
