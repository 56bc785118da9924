"""JPEG camera images, decoded with OpenCV when it is installed (imported lazily: it is optional)."""

from __future__ import annotations

import functools

import numpy as np

from tacforcing.client.protocol.errors import invalid
from tacforcing.client.protocol.tensors import Jpeg


@functools.cache
def _cv2():  # noqa: ANN202 - the module or None
    try:
        import cv2
    except ImportError:
        return None
    return cv2


def jpeg_supported() -> bool:
    return _cv2() is not None


def decode_jpeg(image: Jpeg, name: str) -> np.ndarray:
    """RGB uint8 (h, w, 3); INVALID_ARGUMENT when undecodable or not the declared shape."""
    cv2 = _cv2()
    if cv2 is None:
        raise invalid("this server cannot decode JPEG (opencv is not installed): send RAW images")
    buf = np.frombuffer(image.data, np.uint8)
    bgr = cv2.imdecode(buf, cv2.IMREAD_COLOR) if buf.size else None
    if bgr is None:
        raise invalid(f"image {name!r}: not a decodable JPEG")
    if bgr.shape != tuple(image.shape):
        raise invalid(f"image {name!r}: JPEG decodes to {list(bgr.shape)}, declared {list(image.shape)}")
    return np.ascontiguousarray(bgr[..., ::-1])
