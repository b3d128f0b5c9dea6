# TrajBooster for the G1 physics task suite: post-pre-train on retargeted Agibot triplets whose state and
# action channels are those of the suite's demonstrations, post-train on those demonstrations, score the
# policy in closed loop.
#   bundled Agibot-World sample -> G1 retargeting with the arm IK turning the waist yaw (as the demonstrator)
#   -> triplets with the waist in state and action (33 action columns, the task demonstrations' layout)
#   -> post-pre-training -> post-training on `trajbooster g1-make-task-demos` output -> closed-loop table
#
#   trajbooster g1-make-task-demos runs/task_demos --episodes-per-task 100
#   trajbooster run configs/agibot_to_g1_tasks.yaml --set training.post_train_dataset=runs/task_demos
name: agibot_to_g1_tasks
output_dir: runs/agibot_to_g1_tasks
seed: 0

source:
  type: agibot            # root omitted: the bundled sample
  cameras: [head]

workspace_mapper:
  type: agibot_to_target
  target_dataset:
    root: plugins/unitree_g1_target/trajbooster_g1/demos/data/g1_sim_demos
    kinematics: {type: g1}

ee_mapper:
  type: dex3

retarget:
  type: g1_hierarchical
  num_envs: 32
  arm_ik: {type: dls, iterations_per_step: 1, waist: yaw}   # the demonstrator's waist: yaw solved, roll and pitch held
  export_waist: true
  manager: {type: planner}
  worker: {type: model_based}

export:
  repo_id: trajbooster/agibot_to_g1_tasks
  format: v3
  cameras: {head: ego_view}
  image_size: [128, 128]
  shard_size: 4

policy:
  type: gr00t_flow
  preset: tiny
  image_size: [64, 64]
  ppt: {steps: 1000, batch_size: 32, lr: 0.001}
  post_train: {steps: 5000, batch_size: 32, lr: 0.001}

training:
  ppt: true
  post_train_dataset: runs/task_demos
  closed_loop: {episodes_per_cell: 10, video_per_task: 4}

execution:
  backend: local

task_suite:
  type: g1_tasks
