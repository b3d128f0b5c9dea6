"""Vision-language backbones of the ``gr00t_flow`` policy."""
