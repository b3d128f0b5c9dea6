# HOMIE-style worker (REFERENCE sections 4 and 9): 6 frames x 76, oldest first; 12 leg actions.
note: "HOMIE-style lower-body policy: 50 Hz, 6 x 76 inputs, 12 leg actions around the default pose, trained with waist roll / pitch locked"
terms:
  - {name: command, scale: [2.0, 2.0, 0.5]}   # 0.25 on the real robot's yaw
  - {name: height}
  - {name: ang_vel, scale: 0.5}
  - {name: gravity}
  - {name: joint_pos}
  - {name: joint_vel, scale: 0.05}
  - {name: last_action}
history: 6
joints: [left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint, left_ankle_pitch_joint, left_ankle_roll_joint, right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint, right_ankle_pitch_joint, right_ankle_roll_joint, waist_yaw_joint, left_shoulder_pitch_joint, left_shoulder_roll_joint, left_shoulder_yaw_joint, left_elbow_joint, left_wrist_roll_joint, left_wrist_pitch_joint, left_wrist_yaw_joint, right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint, right_elbow_joint, right_wrist_roll_joint, right_wrist_pitch_joint, right_wrist_yaw_joint]
action_joints: [left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint, left_ankle_pitch_joint, left_ankle_roll_joint, right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint, right_ankle_pitch_joint, right_ankle_roll_joint]
action_scale: 0.25
held_joints: [waist_roll_joint, waist_pitch_joint]
control_dt: 0.02
vx: [-0.8, 1.2]
vy: [-0.5, 0.5]
vyaw: [-0.8, 0.8]
height: [0.24, 0.74]
# measured on such a policy in MuJoCo (REFERENCE 9): no motion for |v| <= ~0.2 m/s, |vyaw| <= ~0.3 rad/s,
# pelvis ~2 cm above the command. The dead band is the smallest magnitude executed, so just above those;
# `trajbooster g1-calibrate-worker` measures both for your file
dead_band: [0.25, 0.25, 0.35]
height_offset: 0.02
