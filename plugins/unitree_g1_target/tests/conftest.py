"""Headless rendering for the plugin's tests (MuJoCo reads MUJOCO_GL at its first import)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
