"""Face rigs: the ``FaceRig`` model, importers (ICT-FaceKit, OBJ folders), the built-in head, native I/O."""

from .model import PART_ID, PART_NAMES, FaceRig, evaluate_numpy

__all__ = ["FaceRig", "PART_NAMES", "PART_ID", "evaluate_numpy"]
