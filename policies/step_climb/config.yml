env_id: WheelLeg/StepClimb-v0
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
policy_kwargs: dict(log_std_init=-1.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))
normalize: true
env_kwargs:
  step_height_range:
  - 0.1
  - 0.2
  reward_weights:
    success: 10.0
    effort: -0.5
    action_rate: -0.5
    action_smoothness: -0.25
    motor_power: -0.2
    wheel_impact: -3.0
    roll_pitch_rate: -0.5
    motor_saturation: -5.0
    action_bound: -20.0
    early_end: -6.0
  action_filter_hz: 4.0
  end_on_success: true
  randomize: true
warm_start:
  steps: 150000
  epochs: 20
  log_std: -2.3
  critic_steps: 100000
  batch_size: 256
  learning_rate: 0.001
  dagger_rounds: 2
  dagger_steps: 50000
  policy: gentle_climb
caps: null
regularisation_ramp: null
curriculum: null
eval_freq: 50000
eval_episodes: 20
checkpoint_freq: 100000
seed: 0
wheelleg_version: 0.6.0
observation_shape:
- 61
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
  - 61
  action_shape:
  - 10
  normalize: true
training:
  warm_start:
    policy: gentle_climb
    env_steps: 250000
    clone_mse: 8.9e-05
  env_steps: 100352
  wall_minutes_this_session: 16.97
  final_step_height_range: null
  final_curriculum_state: {}
  success_window_episodes: 100
