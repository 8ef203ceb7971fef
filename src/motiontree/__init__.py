"""motiontree: intelligent third-person control of a mocap-driven 3D avatar.

The core (``motion``, ``graph``, ``scene``, ``planner``, ``control``) is engine-agnostic and
imports neither panda3d nor matplotlib; ``viewer`` is the Panda3D program.
"""

__version__ = "0.1.0"
