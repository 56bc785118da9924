"""Camera-frame encoding for the wire: RAW by default, JPEG when asked for and the server decodes it.

JPEG needs an encoder the light client install does not ship: OpenCV (``opencv-python-headless``)
is imported only when JPEG is actually used.
"""

from __future__ import annotations

import numpy as np

from tacforcing.client.protocol.tensors import Jpeg


def encode_jpeg(image: np.ndarray, quality: int = 90) -> Jpeg:
    """An RGB uint8 (h, w, 3) frame as a :class:`Jpeg` (raises ModuleNotFoundError without OpenCV)."""
    import cv2  # optional dependency, deliberately lazy

    ok, buf = cv2.imencode(
        ".jpg", np.ascontiguousarray(image[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality]
    )
    if not ok:
        raise ValueError("JPEG encoding failed")
    return Jpeg(buf.tobytes(), tuple(image.shape))


def encode_images(
    images: dict[str, np.ndarray], encoding: str, quality: int = 90
) -> dict[str, np.ndarray | Jpeg]:
    """Every camera frame in ``encoding`` ("raw" or "jpeg")."""
    if encoding == "raw":
        return {cam: np.ascontiguousarray(img, np.uint8) for cam, img in images.items()}
    if encoding == "jpeg":
        return {cam: encode_jpeg(img, quality) for cam, img in images.items()}
    raise ValueError(f"unknown image encoding {encoding!r} (raw or jpeg)")
