"""TrajBooster target plugin ``urdf_arms``: retargeting onto any fixed-base robot with two arms from a URDF."""
