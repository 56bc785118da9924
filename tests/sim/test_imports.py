"""`import tacforcing.sim` and its CLI plugins stay light: no MuJoCo, never torch."""

import subprocess
import sys


def test_sim_package_import_is_light():
    code = (
        "import sys, tacforcing.sim, tacforcing.sim.commands; "
        "assert 'mujoco' not in sys.modules and 'torch' not in sys.modules, sorted(sys.modules)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
