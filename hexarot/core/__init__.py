"""The generic closed-loop core: any mechanism written as a URDF tree plus a sidecar naming
its loop closures, actuated joints, locked joints and task (format ``hexarot-mechanism/2``,
``docs/mechanism-format.md``). Knows nothing of any particular machine."""

from .continuation import ForwardKinematics
from .description import (
    FORMAT,
    FORMAT_V1,
    Closure,
    MechanismDescription,
    Task,
    description_from_dict,
    description_to_dict,
    read_description,
    write_description,
)
from .dynamics import InverseDynamicsResult, TaskSpaceDynamics
from .kinematics import SingularityMeasures, euler_from_rotation, rotation_from_euler
from .mechanism import Mechanism, load_mechanism

__all__ = [
    "FORMAT",
    "FORMAT_V1",
    "Closure",
    "Task",
    "MechanismDescription",
    "description_from_dict",
    "description_to_dict",
    "read_description",
    "write_description",
    "Mechanism",
    "load_mechanism",
    "InverseDynamicsResult",
    "TaskSpaceDynamics",
    "SingularityMeasures",
    "ForwardKinematics",
    "euler_from_rotation",
    "rotation_from_euler",
]
