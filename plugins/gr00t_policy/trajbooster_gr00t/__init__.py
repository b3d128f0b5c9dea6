"""TrajBooster policy plugin: the ``gr00t_flow`` backend."""

import trajbooster  # noqa: F401  (first: sets OpenMP's wait policy before any module here loads torch)
