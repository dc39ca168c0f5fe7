# Deploy file of runs/walk28/go2-flat-randpol-transfer-s1/checkpoints/model_000470.safetensors (written by randpol 0.1.0).
# Unitree RL Lab layout. SDK motor order: stiffness, damping. Policy order:
# default_joint_pos, actions scale/offset, joint_pos_rel, joint_vel_rel,
# last_action. joint_ids_map[i] = SDK motor of policy joint i. Each observation
# element is clipped, then scaled (scale_first false, the default).
# The observation normalizer is folded into policy.onnx: feed it the clipped, scaled observation.
joint_ids_map:
- 3
- 0
- 9
- 6
- 4
- 1
- 10
- 7
- 5
- 2
- 11
- 8
step_dt: 0.02
stiffness:
- 25.0
- 25.0
- 25.0
- 25.0
- 25.0
- 25.0
- 25.0
- 25.0
- 25.0
- 25.0
- 25.0
- 25.0
damping:
- 0.5
- 0.5
- 0.5
- 0.5
- 0.5
- 0.5
- 0.5
- 0.5
- 0.5
- 0.5
- 0.5
- 0.5
default_joint_pos:
- 0.1
- -0.1
- 0.1
- -0.1
- 0.8
- 0.8
- 1.0
- 1.0
- -1.5
- -1.5
- -1.5
- -1.5
commands:
  base_velocity:
    ranges:
      lin_vel_x:
      - 0.0
      - 1.0
      lin_vel_y:
      - 0.0
      - 0.0
      ang_vel_z:
      - -1.0
      - 1.0
      heading: null
actions:
  JointPositionAction:
    clip: null
    joint_names:
    - .*
    scale:
    - 0.25
    - 0.25
    - 0.25
    - 0.25
    - 0.25
    - 0.25
    - 0.25
    - 0.25
    - 0.25
    - 0.25
    - 0.25
    - 0.25
    offset:
    - 0.1
    - -0.1
    - 0.1
    - -0.1
    - 0.8
    - 0.8
    - 1.0
    - 1.0
    - -1.5
    - -1.5
    - -1.5
    - -1.5
    joint_ids: null
observations:
  base_ang_vel:
    params: {}
    clip:
    - -100.0
    - 100.0
    scale:
    - 0.2
    - 0.2
    - 0.2
    history_length: 1
  projected_gravity:
    params: {}
    clip:
    - -100.0
    - 100.0
    scale:
    - 1.0
    - 1.0
    - 1.0
    history_length: 1
  velocity_commands:
    params:
      command_name: base_velocity
    clip:
    - -100.0
    - 100.0
    scale:
    - 1.0
    - 1.0
    - 1.0
    history_length: 1
  joint_pos_rel:
    params: {}
    clip:
    - -100.0
    - 100.0
    scale:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    history_length: 1
  joint_vel_rel:
    params: {}
    clip:
    - -100.0
    - 100.0
    scale:
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    - 0.05
    history_length: 1
  last_action:
    params: {}
    clip:
    - -100.0
    - 100.0
    scale:
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    - 1.0
    history_length: 1
