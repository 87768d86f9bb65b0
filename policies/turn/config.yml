env_id: WheelLeg/Turn-v0
n_envs: 4
n_timesteps: 2600000
policy: MlpPolicy
n_steps: 512
batch_size: 256
n_epochs: 5
gamma: 0.99
gae_lambda: 0.95
learning_rate: 0.0003
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
policy_kwargs: dict(log_std_init=-1.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))
normalize: true
env_kwargs:
  end_on_success: true
  reward_weights:
    success: 10.0
    effort: -0.5
    action_rate: -0.5
    action_smoothness: -0.25
    motor_power: -0.2
    wheel_impact: -6.0
    roll_pitch_rate: -0.1
    motor_saturation: -10.0
    action_bound: -20.0
    early_end: -1.0
    yaw_rate_excess: -4.0
  action_filter_hz: 4.0
  randomize: true
  max_yaw_rate: 0.8
caps:
  temporal: 0.01
  spatial: 0.005
  sigma: 0.05
  after: 1400000
regularisation_ramp:
  start: 0.1
  steps: 1000000
curriculum: null
eval_freq: 50000
eval_episodes: 20
checkpoint_freq: 100000
seed: 0
wheelleg_version: 0.6.0
observation_shape:
- 62
action_shape:
- 10
policy_architecture:
  format: wheelleg-policy-1
  policy_class: ActorCriticPolicy
  net_arch:
    pi:
    - 128
    - 128
    vf:
    - 128
    - 128
  activation_fn: Tanh
  log_std_init: -1.0
  share_features_extractor: true
  observation_shape:
  - 62
  action_shape:
  - 10
  normalize: true
training:
  env_steps: 2600768
  wall_minutes_this_session: 46.95
  final_step_height_range: null
  final_curriculum_state: {}
  success_window_episodes: 100
