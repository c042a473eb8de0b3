"""augment: synthetic 4D face data for training face trackers.

Flow (each stage imports only earlier ones): recipe → sampling → motion decode → scene build →
render → write. Public API re-exports only.
"""

__version__ = "0.1.0"

from .errors import AugmentError, InputError, RigMismatchError  # noqa: E402
from .rig.model import FaceRig  # noqa: E402

__all__ = ["__version__", "AugmentError", "InputError", "RigMismatchError", "FaceRig"]
