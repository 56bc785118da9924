"""Robot adapters: the protocol (:mod:`.base`), the MuJoCo simulator (:mod:`.sim`, MuJoCo loads only
when one is made) and a skeleton for real hardware (:mod:`.hardware_template`)."""

from tacforcing.client.robots.base import Observation, Robot, RobotSpec, RobotStatus

__all__ = ["Observation", "Robot", "RobotSpec", "RobotStatus"]
