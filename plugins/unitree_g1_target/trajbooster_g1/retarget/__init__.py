"""The ``g1_hierarchical`` retarget model (arm IK + manager + worker) and its reference timeline."""

from trajbooster_g1.retarget.model import G1HierarchicalConfig, G1HierarchicalRetarget
from trajbooster_g1.retarget.reference import Reference, build_reference

__all__ = ["G1HierarchicalConfig", "G1HierarchicalRetarget", "Reference", "build_reference"]
