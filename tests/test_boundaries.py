"""Import directions: the robot client stays light; the CLI's help needs no heavy module."""

import subprocess
import sys

HEAVY = ("torch", "mujoco", "rerun", "cv2")


def modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sys.modules))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(out.stdout.split())


def test_client_imports_no_heavy_module():
    loaded = modules_after("import tacforcing.client, tacforcing.client.cli")
    assert not [m for m in HEAVY if m in loaded]
    assert not [m for m in loaded if m.startswith(("tacforcing.server", "tacforcing.sim"))]


def test_cli_help_is_light_and_lists_commands():
    code = "import sys\nfrom tacforcing.client.cli import build_parser\nbuild_parser().format_help()"
    loaded = modules_after(code)
    assert not [m for m in HEAVY if m in loaded]
    out = subprocess.run(
        [sys.executable, "-m", "tacforcing.client.cli", "--help"], capture_output=True, text=True
    )
    assert out.returncode == 0 and "bench" in out.stdout


def test_model_package_does_not_import_serving_or_training():
    loaded = modules_after("import tacforcing.server.model")
    assert not [
        m for m in loaded if m.startswith(("tacforcing.server.serving", "tacforcing.server.training"))
    ]
