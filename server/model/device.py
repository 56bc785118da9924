"""``--device`` checked before anything moves to it: one line with the fix instead of torch's
``AssertionError: Torch not compiled with CUDA enabled`` traceback."""

from __future__ import annotations

import torch

from tacforcing.client.errors import UsageError

CUDA_WHEELS = "https://download.pytorch.org/whl/cu126"  # a CUDA build of the same torch version


def check_device(device: str) -> torch.device:
    """``device`` as a torch device when this machine and this torch can use it."""
    try:
        where = torch.device(device)
    except (RuntimeError, ValueError) as exc:
        raise UsageError(
            f"--device {device!r} is not a torch device ({exc}); use cpu, cuda or cuda:N"
        ) from None
    if where.type != "cuda":
        return where
    version = torch.__version__.split("+")[0]
    if torch.version.cuda is None:
        raise UsageError(
            f"--device {device}: this torch ({torch.__version__}) has no CUDA: install a CUDA build "
            f"(pip install torch=={version} --index-url {CUDA_WHEELS}) or use --device cpu"
        )
    count = torch.cuda.device_count()
    if count == 0:
        raise UsageError(
            f"--device {device}: torch has CUDA {torch.version.cuda} but sees no GPU; use --device cpu"
        )
    if where.index is not None and where.index >= count:
        raise UsageError(f"--device {device}: this machine has {count} GPU(s), cuda:0 … cuda:{count - 1}")
    return where
