"""The G1 robot model: names and gains, URDF assets, Pinocchio model and MuJoCo model builder."""
