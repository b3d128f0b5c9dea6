"""Vectorised MuJoCo simulation of the G1: N independent environments (one MjModel, one MjData each)."""

from trajbooster_g1.sim.observation import Observation
from trajbooster_g1.sim.vec_env import SimConfig, VecSim

__all__ = ["Observation", "SimConfig", "VecSim"]
