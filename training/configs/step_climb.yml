# PPO hyperparameters for WheelLeg/StepClimb-v0 (RL Zoo keys). Override with --set key=value.
env_id: WheelLeg/StepClimb-v0
n_envs: 4
n_timesteps: 2500000
policy: MlpPolicy
n_steps: 512            # per env: 2048 transitions per rollout
batch_size: 256
n_epochs: 5
gamma: 0.99
gae_lambda: 0.95
learning_rate: 3.0e-4
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
normalize: true         # VecNormalize on observations and rewards
env_kwargs:
  step_height_range: [0.05, 0.10]
  # deployable motion: smoothness, effort and impact regularisation (signed weights, per second),
  # a 4 Hz low-pass between policy and robot, and a randomised robot and world every episode
  reward_weights: {effort: -0.5, action_rate: -1.0, action_smoothness: -0.25, motor_power: -0.1,
                   wheel_impact: -1.0, roll_pitch_rate: -0.05}
  action_filter_hz: 4.0
  randomize: true
# raise the upper step height while the recent success rate is high
curriculum:
  success_threshold: 0.7
  window: 100           # episodes
  increment: 0.01       # m added to the upper bound per promotion
  max_height: 0.22      # m
eval_freq: 50000        # environment steps between evaluations
eval_episodes: 20
checkpoint_freq: 100000
