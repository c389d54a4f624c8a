"""The spatial core: one IK over any robot model (planar base or free flyer, any arm).

Files follow the maths: ``tasks`` (which rows), ``rows`` (the generalized Jacobian and the
zero-torque rows, Eqs. 23-25, 34), ``methods`` (exact gj / egj behind one registry),
``momentum_model`` (the IK's own model, Eqs. 27-28, 31), ``planner`` (the paper's open loop,
Sec. 5.1) and ``closed_loop`` (measured state in, arm rates out).
"""

from uamqp.core.closed_loop import CoreClosedLoopController
from uamqp.core.methods import (
    CORE_METHODS,
    CoreExtendedGeneralizedJacobian,
    CoreGeneralizedJacobian,
    CoreMethod,
    CoreStepResult,
    make_core_method,
    register_core_method,
)
from uamqp.core.momentum_model import CoreMomentumModel, ModelRates
from uamqp.core.planner import CorePlan, integrate_configuration, plan_open_loop_core
from uamqp.core.rows import CoreRows, RowBuilder, base_momentum
from uamqp.core.tasks import PLANAR_TASK, TaskSpec

__all__ = [
    "CORE_METHODS",
    "PLANAR_TASK",
    "CoreClosedLoopController",
    "CoreExtendedGeneralizedJacobian",
    "CoreGeneralizedJacobian",
    "CoreMethod",
    "CoreMomentumModel",
    "CorePlan",
    "CoreRows",
    "CoreStepResult",
    "ModelRates",
    "RowBuilder",
    "TaskSpec",
    "base_momentum",
    "integrate_configuration",
    "make_core_method",
    "plan_open_loop_core",
    "register_core_method",
]
