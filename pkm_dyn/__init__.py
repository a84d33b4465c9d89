"""pkm-dyn: dynamics of lower-mobility parallel manipulators by screw theory and virtual work
(*Dynamic Modelling of Lower Mobility Parallel Manipulators*, see ``docs/method.md``), cross-checked against a Pinocchio closed-loop model."""
from .description import Description, load_description
from .errors import DescriptionError, KinematicsError, PkmDynError, SingularityError, TrajectoryError, WorkspaceError

__version__ = "0.1.0"
__all__ = [
    "Description", "load_description", "PkmDynError", "DescriptionError", "TrajectoryError",
    "KinematicsError", "WorkspaceError", "SingularityError", "__version__",
]
