"""VMS for Python: the Unitree G1 whole-body tracking environment of KungfuBot2 (the Rust
simulator and task of ``vms train``) as a gymnasium vector env, the motion readers of
``vms motion inspect`` and the robot's kinematics.

    import vms
    env = vms.TrackingEnv(preset="smoke", num_envs=4)
    obs, info = env.reset(seed=0)

Modules: ``vms.motion`` (``load``), ``vms.robot`` (``fk``, ``info``); ``vms.rsl_rl`` adapts the
env to rsl-rl-lib's ``VecEnv`` (needs PyTorch and rsl-rl-lib).
"""

from . import motion, robot
from .env import G1_DOF, TrackingEnv

__all__ = ["TrackingEnv", "G1_DOF", "motion", "robot"]
