"""Multibody models of the paper's §7.2: rigid bodies in track-following coordinates,
linear spring-damper suspension elements, gravity and wheel-rail contact; wheelset, bogie
and vehicle assemblies with the ML95 parameters of Tab. 4."""

from ._assembly import MODEL_KINDS, MotionState, SpringDampers, VehicleModel, build_vehicle
from ._kinematics import body_motion, body_pose, euler_zxy, generalized_acceleration
from ._parameters import VehicleParameters

__all__ = [
    "MODEL_KINDS",
    "MotionState",
    "SpringDampers",
    "VehicleModel",
    "VehicleParameters",
    "body_motion",
    "body_pose",
    "build_vehicle",
    "euler_zxy",
    "generalized_acceleration",
]
