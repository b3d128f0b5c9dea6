# Any LeRobot v3 dataset onto the G1: the bundled LeRobot dataset of two SO-101 arms simulated in MuJoCo
# (plugins/lerobot_source, regenerate with `trajbooster lerobot-make-sample`).
#   LeRobot v3 dataset (joint columns in degrees, gripper in percent, front camera, tasks as language)
#   -> end-effector poses by forward kinematics through example-robot-data's so101.urdf (Pinocchio),
#      each arm's base placed in the G1's target_workspace by `base` (so the mapper passes through: identity)
#   -> Dex-3 hand mapping -> hierarchical G1 retargeting in MuJoCo -> LeRobot v3 triplets
name: lerobot_so_arm_to_g1
output_dir: runs/lerobot_so_arm_to_g1
seed: 0

source:
  type: lerobot
  root: plugins/lerobot_source/trajbooster_lerobot/sample_data/so_arm_pair
  frame: target_workspace          # the bases below place both arms in the G1's workspace
  cameras: {head: observation.images.front}
  left:
    pose:
      kind: fk
      robot: so_arm                 # example-robot-data robots/so_arm_description
      urdf_file: so101.urdf
      ee_frame: gripper_frame_link
      column: observation.state
      joint_unit: deg
      joints:                       # URDF joint: channel name in observation.state
        shoulder_pan: left_shoulder_pan.pos
        shoulder_lift: left_shoulder_lift.pos
        elbow_flex: left_elbow_flex.pos
        wrist_flex: left_wrist_flex.pos
        wrist_roll: left_wrist_roll.pos
    base: {position: [0.0, 0.2, 0.8]}            # the arm's base_link in target_workspace (m)
    ee_rotation: [0.70710678, 0.0, -0.70710678, 0.0]   # gripper z (along the jaws) -> G1 hand x
    gripper: {column: observation.state, channel: left_gripper.pos, open: 100.0, closed: 0.0}
  right:
    pose:
      kind: fk
      robot: so_arm
      urdf_file: so101.urdf
      ee_frame: gripper_frame_link
      column: observation.state
      joint_unit: deg
      joints:
        shoulder_pan: right_shoulder_pan.pos
        shoulder_lift: right_shoulder_lift.pos
        elbow_flex: right_elbow_flex.pos
        wrist_flex: right_wrist_flex.pos
        wrist_roll: right_wrist_roll.pos
    base: {position: [0.0, -0.2, 0.8]}
    ee_rotation: [0.70710678, 0.0, -0.70710678, 0.0]
    gripper: {column: observation.state, channel: right_gripper.pos, open: 100.0, closed: 0.0}

workspace_mapper:
  type: identity

ee_mapper:
  type: dex3

retarget:
  type: g1_hierarchical
  num_envs: 2
  manager: {type: planner}
  worker: {type: model_based}

export:
  repo_id: trajbooster/lerobot_so_arm_to_g1
  cameras: {head: ego_view}
  image_size: [64, 64]
  shard_size: 2

execution:
  backend: local
