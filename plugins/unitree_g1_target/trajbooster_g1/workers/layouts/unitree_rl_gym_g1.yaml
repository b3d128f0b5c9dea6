# Unitree's published G1 walking policy (unitree_rl_gym, REFERENCE 9): 47 inputs with a 0.8 s gait phase,
# a TorchScript LSTM keeping its memory inside the module (run batched by the policy_file worker).
note: "unitree_rl_gym G1: 47-D (ang vel * 0.25, gravity, command * [2, 2, 0.25], 12 leg q - q0, 12 qd * 0.05, 12 actions, sin/cos phase), no height command, trained on a 12-DoF G1 with a rigid upper body"
terms:
  - {name: ang_vel, scale: 0.25}
  - {name: gravity}
  - {name: command, scale: [2.0, 2.0, 0.25]}
  - {name: joint_pos}
  - {name: joint_vel, scale: 0.05}
  - {name: last_action}
  - {name: phase}
history: 1
gait_period: 0.8
joints: [left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint, left_ankle_pitch_joint, left_ankle_roll_joint, right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint, right_ankle_pitch_joint, right_ankle_roll_joint]
action_joints: [left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint, left_ankle_pitch_joint, left_ankle_roll_joint, right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint, right_ankle_pitch_joint, right_ankle_roll_joint]
action_scale: 0.25
held_joints: [waist_yaw_joint, waist_roll_joint, waist_pitch_joint]   # rigid upper body in training
control_dt: 0.02
vx: [-1.0, 1.0]       # legged_gym default ranges (assumed; REFERENCE 9 does not give them)
vy: [-1.0, 1.0]
vyaw: [-1.0, 1.0]
trained_mass: 32.0
trained_joints: [left_hip_pitch_joint, left_hip_roll_joint, left_hip_yaw_joint, left_knee_joint, left_ankle_pitch_joint, left_ankle_roll_joint, right_hip_pitch_joint, right_hip_roll_joint, right_hip_yaw_joint, right_knee_joint, right_ankle_pitch_joint, right_ankle_roll_joint]
