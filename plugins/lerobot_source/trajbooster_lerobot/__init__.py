"""TrajBooster source plugin ``lerobot``: any LeRobot v3 dataset as source episodes."""
