# The whole TrajBooster pipeline on the bundled data (what `make demo` runs).
#   bundled Agibot-World sample (13 episodes, 4 tasks)
#   -> Agibot -> G1 workspace mapping (x z-scored against G1 statistics, y x 0.6667, z clipped)
#   -> Dex-3 hand mapping -> hierarchical G1 retargeting in MuJoCo (arm IK + manager + worker)
#   -> LeRobot v3 triplets <source head video, source language, G1 action>
#   -> post-pre-training of the tiny GR00T-style flow-matching policy on them
#   -> post-training on the project's simulated G1 demonstrations (G1 head camera)
#   -> offline evaluation on held-out demonstrations -> report
name: default
output_dir: runs/default
seed: 0

source:
  type: agibot            # root omitted: the bundled sample
  cameras: [head]

workspace_mapper:
  type: agibot_to_target
  # G1 statistics by forward kinematics of the arm (and waist) joint states of G1-domain data:
  # the simulated G1 demonstrations shipped with the G1 plugin.
  target_dataset:
    root: plugins/unitree_g1_target/trajbooster_g1/demos/data/g1_sim_demos
    kinematics: {type: g1}

ee_mapper:
  type: dex3

retarget:
  type: g1_hierarchical
  num_envs: 32
  manager: {type: planner}
  worker: {type: model_based}

export:
  repo_id: trajbooster/agibot_to_g1
  format: v3            # v2.1: the layout Isaac-GR00T N1.5's loader reads (README: Using the exported dataset)
  cameras: {head: ego_view}
  image_size: [128, 128]
  shard_size: 4

policy:
  type: gr00t_flow
  preset: tiny
  image_size: [64, 64]
  ppt: {steps: 300, batch_size: 16, lr: 0.001}
  post_train: {steps: 200, batch_size: 16, lr: 0.0005, episodes: [0, 1, 3, 4, 6, 7, 9, 10]}

training:
  ppt: true
  post_train_dataset: plugins/unitree_g1_target/trajbooster_g1/demos/data/g1_sim_demos
  eval_episodes: [2, 5, 8, 11]   # one held-out demonstration per task variant
  closed_loop: {episodes_per_cell: 1, video_per_task: 4}   # the policy in the physics task suite (task_suite)

execution:
  backend: local

# physics tasks for `trajbooster closed-loop` (and the evaluate stage when training.closed_loop.episodes_per_cell > 0)
task_suite:
  type: g1_tasks
