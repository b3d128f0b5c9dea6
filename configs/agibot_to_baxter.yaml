# The bundled Agibot-World sample onto Rethink Baxter (example-robot-data), kinematic retargeting, no policy.
#   bundled Agibot-World sample (13 episodes, 4 tasks)
#   -> Agibot -> Baxter workspace (x z-scored against Baxter's reachable tabletop workspace, y x 1.6,
#      z clipped to the band Baxter reaches in front of it)
#   -> parallel gripper mapping -> Pinocchio IK of both arms (urdf_arms) -> LeRobot v3 triplets
# Baxter's workspace statistics: `trajbooster urdf-arms-workspace --robot baxter --z-min 0.75 --z-max 1.4
#   --output plugins/urdf_arms_target/trajbooster_urdf_arms/workspace/baxter.json`
name: agibot_to_baxter
output_dir: runs/agibot_to_baxter
seed: 0

source:
  type: agibot            # root omitted: the bundled sample
  cameras: [head]

workspace_mapper:
  type: agibot_to_target
  target_stats: plugins/urdf_arms_target/trajbooster_urdf_arms/workspace/baxter.json
  # Baxter's shoulders are wide (s1 at y = +-0.31 m; its reachable tabletop hands average y = +-0.59 m): Agibot's
  # hands (y ~ +-0.24 m) scaled by 1.6, and kept at or above 0.85 m (Baxter's base stands 0.924 m high), keep the
  # forearms off the torso. Chosen on the sample (docs/experiments/urdf_arms.md): 100 % valid frames; with
  # beta 1.0 and z_min 0.75 the right forearm touches the torso on 44 % of the frames.
  beta: 1.6
  z_min: 0.85
  z_max: 1.4
  # Baxter's gripper frame (z out of the gripper, fingers along y) in the Agibot flange frame (z approach,
  # x jaw axis): a -90 deg turn about z
  ee_axes_rotation: [0.70710678, 0.0, 0.0, -0.70710678]

ee_mapper:
  type: parallel_gripper
  robot: baxter

retarget:
  type: urdf_arms
  robot: baxter
  max_pos_err: 0.05

export:
  repo_id: trajbooster/agibot_to_baxter
  cameras: {head: head}
  image_size: [128, 128]
  shard_size: 4

execution:
  backend: local
