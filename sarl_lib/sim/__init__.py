"""The simulated arm: IK, joint controller, plant and FK.

Tool reference -> IK -> joint controller -> plant -> FK (thesis Fig. 1-4). A planar two-link arm in the
vertical x-y plane (gravity along -y, q1 measured from +x), parameters of the original implementation (facts
§1.1).  Two plants with the same run API (:class:`~sarl_lib.sim.plant.Plant`):

- :class:`Arm` simulates it in pybullet (:mod:`sarl_lib.sim.arm`; pybullet is imported when the first one
  is built, so importing this package does not import pybullet);
- :class:`AnalyticArm` integrates the same equations of motion in plain Python floats
  (:mod:`sarl_lib.sim.analytic`), the reference for tests and benchmarks.

Modules: ``config`` (ArmConfig), ``kinematics`` (FK, Jacobian, both IKs, the joint reference),
``dynamics`` (equations of motion, the controller), ``plant`` (the shared run API and rollout record),
``analytic`` and ``arm``.
"""

from sarl_lib.sim.analytic import AnalyticArm
from sarl_lib.sim.arm import Arm
from sarl_lib.sim.config import ArmConfig
from sarl_lib.sim.kinematics import IKStuckError, forward_kinematics
from sarl_lib.sim.plant import ArmRollout

__all__ = ["AnalyticArm", "Arm", "ArmConfig", "ArmRollout", "IKStuckError", "forward_kinematics"]
