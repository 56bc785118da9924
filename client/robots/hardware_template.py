"""Where a real arm + hand driver plugs in: copy this class and fill in the methods marked TODO.

Nothing here talks to hardware; every driver method raises NotImplementedError until written. The
control loop (:mod:`tacforcing.client.loop`) needs exactly the :class:`~tacforcing.client.robots.base.Robot`
protocol; run it with ``LoopOptions(realtime=True)`` so ticks are paced at ``control_hz``.

Units and layout (those the served model was trained on; the simulator's are the reference):
  * action, float32 (16,): per hand (left, then right) wrist x, y, z displacement from the hand's
    home pose in metres (world axes), roll, pitch, yaw in radians, thumb and index closure in metres
    (0 = open). Absolute position *targets*, not velocities. Convert to your arm's joint or Cartesian
    frame in :meth:`apply`.
  * proprio, float32 (32,): per hand 8 measured positions in the action layout, then their 8 velocities.
  * tactile, float32 (4, 5, 16, 16): fingertips lh_thumb, lh_index, rh_thumb, rh_index; channels per
    taxel: 0 normal force (N), 1 shear along the pad's width and 2 along the finger (N, signed, the
    force the object exerts on the pad), 3 and 4 the object's slip velocity relative to the pad along
    the same axes (m/s, signed), on a 16 x 16 grid over the 20 mm pad (sim_robot/README.md). Resample
    your sensor to this grid and these physical units; the model normalises them itself.
  * images: uint8 RGB (h, w, 3) per camera name the server lists (``top``, ``left_wrist``, ``right_wrist``).

Rates and timing:
  * ``apply`` and ``hold`` are called once per control tick (30 Hz: 33.3 ms). Each must return
    quickly (send the target, do not wait for the motion); the loop sleeps out the rest of the tick.
  * ``read_tactile`` is called right after a block's last tick: return the touch felt during that
    block (e.g. the latest frame, or the mean over the last tick), never older data.
  * Between blocks the loop waits for the server; if a reply is more than one tick late it calls
    ``hold`` every tick until it arrives.

Safety (the driver's own, on top of the client's checks):
  * ``spec.action_low/high`` and ``spec.max_step`` must be limits you trust: the client rejects whole
    blocks outside them, but your driver must still clamp at the hardware level and enforce its own
    force/torque limits, workspace limits and an emergency stop that does not depend on this process.
  * ``hold`` keeps the last commanded target (or the measured pose if nothing was commanded yet). Never
    extrapolate the previous motion.
  * Add a hardware watchdog: if neither ``apply`` nor ``hold`` arrives for a few ticks (this process
    died), the controller itself must hold or stop.
"""

from __future__ import annotations

import numpy as np

from tacforcing.client.robots.base import Observation, RobotSpec, RobotStatus

_HAND_LOW = [-0.25, -0.2, -0.3, -0.8, -0.8, -0.8, 0.0, 0.0]
_HAND_HIGH = [0.25, 0.2, 0.1, 0.8, 0.8, 0.8, 0.07, 0.07]


def template_spec(image_size: int = 64) -> RobotSpec:
    """The simulator-compatible spec; edit limits and ``max_step`` to what your hardware allows."""
    low = np.array(_HAND_LOW * 2, np.float32)
    high = np.array(_HAND_HIGH * 2, np.float32)
    return RobotSpec(
        cameras={c: (image_size, image_size, 3) for c in ("top", "left_wrist", "right_wrist")},
        proprio_shape=(32,),
        tactile_shape=(4, 5, 16, 16),
        action_dim=16,
        control_hz=30.0,
        action_low=low,
        action_high=high,
        max_step=(high - low) * 0.05,  # conservative on hardware: 5 % of the range per tick
    )


class HardwareRobot:
    """Skeleton of a real dual-hand driver. Fill in the TODOs; keep every method fast (< 5 ms)."""

    def __init__(self, spec: RobotSpec | None = None, instruction: str = "") -> None:
        self.spec = spec or template_spec()
        self.instruction = instruction
        self._target: np.ndarray | None = None
        # TODO: open the arm, hand, camera and tactile-sensor connections here.

    def observe(self) -> Observation:
        """Latest camera frames (RGB, resized to ``spec.cameras``), proprio (32,), the instruction."""
        raise NotImplementedError("read cameras and joint encoders")  # TODO

    def read_tactile(self) -> np.ndarray:
        """The touch felt during the block just played, float32 ``spec.tactile_shape``, physical units."""
        raise NotImplementedError("read and resample the fingertip sensors")  # TODO

    def measured_position(self) -> np.ndarray:
        """Measured pose in the action layout (16,), used by ``hold`` before any command."""
        raise NotImplementedError("read the current wrist poses and finger closures")  # TODO

    def send_target(self, target: np.ndarray) -> None:
        """Send one position target to the controllers (non-blocking)."""
        raise NotImplementedError("convert to joint/Cartesian targets and send them")  # TODO

    # The loop's interface: written in terms of the four methods above.
    def last_target(self) -> np.ndarray:
        return self.measured_position() if self._target is None else self._target.copy()

    def apply(self, action: np.ndarray) -> None:
        target = np.clip(np.asarray(action, np.float32), self.spec.action_low, self.spec.action_high)
        self.send_target(target)
        self._target = target

    def hold(self) -> None:
        self.send_target(self.last_target())

    def status(self) -> RobotStatus:
        """Real episodes end when the operator says so: override to wire in a button or task check."""
        return RobotStatus()
