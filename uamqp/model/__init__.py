"""The rigid-body model of a planar aerial manipulator, built on Pinocchio."""

from uamqp.model.builder import UamModel, build_uam_model
from uamqp.model.configuration import UamConfiguration, cross2
from uamqp.model.initial import balanced_last_joint
from uamqp.model.params import GRAVITY_MPS2, LinkParams, UamParams

__all__ = [
    "GRAVITY_MPS2",
    "LinkParams",
    "UamConfiguration",
    "UamModel",
    "UamParams",
    "balanced_last_joint",
    "build_uam_model",
    "cross2",
]
