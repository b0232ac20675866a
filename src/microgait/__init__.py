"""microgait: grasp-based dynamic locomotion of multi-limbed robots in microgravity.

The package mirrors the planning architecture of the method (Fig. 2 of the paper):
robot spec -> course -> wrench analysis -> plan -> execution -> metrics -> study.
"""

# First: choose MuJoCo's headless OpenGL back end before anything imports mujoco.
from microgait import _gl  # noqa: F401

__version__ = "0.1.0"
