# GR00T-WholeBodyControl style balance / walk pair (REFERENCE 9): 6 frames x 86, 15 actions (legs + waist).
# Give the balance file as `path` and the walk file as `walk_path`; the walk policy runs from a command norm of 0.05.
note: "GR00T-WholeBodyControl: 50 Hz, 6 x 86 inputs, 15 actions (12 legs + 3 waist), balance below a command norm of 0.05, walk above"
terms:
  - {name: command, scale: [2.0, 2.0, 0.5]}
  - {name: height}
  - {name: orientation_cmd}
  - {name: ang_vel, scale: 0.5}
  - {name: gravity}
  - {name: joint_pos}
  - {name: joint_vel, scale: 0.05}
  - {name: last_action}
history: 6
joints: [left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint, left_ankle_pitch_joint, left_ankle_roll_joint, right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint, right_ankle_pitch_joint, right_ankle_roll_joint, waist_yaw_joint, waist_roll_joint, waist_pitch_joint, left_shoulder_pitch_joint, left_shoulder_roll_joint, left_shoulder_yaw_joint, left_elbow_joint, left_wrist_roll_joint, left_wrist_pitch_joint, left_wrist_yaw_joint, right_shoulder_pitch_joint, right_shoulder_roll_joint, right_shoulder_yaw_joint, right_elbow_joint, right_wrist_roll_joint, right_wrist_pitch_joint, right_wrist_yaw_joint]
action_joints: [left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint, left_ankle_pitch_joint, left_ankle_roll_joint, right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint, right_ankle_pitch_joint, right_ankle_roll_joint, waist_yaw_joint, waist_roll_joint, waist_pitch_joint]
action_scale: 0.25   # assumed as HOMIE (REFERENCE 9 does not give it): check your export
held_joints: [waist_yaw_joint, waist_roll_joint, waist_pitch_joint]   # driven by the policy itself
control_dt: 0.02
vx: [-0.8, 1.2]
vy: [-0.5, 0.5]
vyaw: [-0.8, 0.8]
height: [0.2, 0.74]
switch_norm: 0.05
