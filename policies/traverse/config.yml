env_id: WheelLeg/Traverse-v0
n_envs: 4
n_timesteps: 100000
policy: MlpPolicy
n_steps: 512
batch_size: 256
n_epochs: 5
gamma: 0.99
gae_lambda: 0.95
learning_rate: 3.0e-05
target_kl: 0.02
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
policy_kwargs: dict(log_std_init=-1.0, net_arch=dict(pi=[256, 256], vf=[128, 128]))
normalize: true
env_kwargs:
  reward_weights:
    speed_tracking: 3.0
    yaw_rate_tracking: 1.5
    effort: -0.5
    action_rate: -0.5
    action_smoothness: -0.25
    motor_power: -0.2
    wheel_impact: -3.0
    roll_pitch_rate: -0.1
    motor_saturation: -5.0
    action_bound: -20.0
    early_end: -1.0
  action_filter_hz: 4.0
  randomize: true
warm_start:
  steps: 200000
  epochs: 20
  log_std: -2.3
  critic_steps: 100000
  batch_size: 256
  learning_rate: 0.001
  dagger_rounds: 6
  dagger_steps: 100000
  policy: terrain_drive
caps: null
regularisation_ramp: null
curriculum: null
eval_freq: 50000
eval_episodes: 10
checkpoint_freq: 50000
seed: 0
wheelleg_version: 0.6.0
observation_shape:
- 226
action_shape:
- 10
policy_architecture:
  format: wheelleg-policy-1
  policy_class: ActorCriticPolicy
  net_arch:
    pi:
    - 256
    - 256
    vf:
    - 128
    - 128
  activation_fn: Tanh
  log_std_init: -1.0
  share_features_extractor: true
  observation_shape:
  - 226
  action_shape:
  - 10
  normalize: true
training:
  warm_start:
    policy: terrain_drive
    env_steps: 800000
    clone_mse: 0.000437
  env_steps: 100352
  wall_minutes_this_session: 52.25
  final_step_height_range: null
  final_curriculum_state:
    terrain_level:
    - 8
    - 5
    - 7
    - 7
  success_window_episodes: 100
