# PPO hyperparameters for WheelLeg/Traverse-v0 (RL Zoo keys). Override with --set key=value.
# The default is Turn's and StepClimb's recipe: a DAgger clone of the scripted teacher
# (scripted:terrain_drive: the wheels and the steering on the command, the legs' stance from the
# height scan), the actor held for the whole run while the critic learns its returns. PPO from the
# command drive's clone lost its level as soon as the actor was free (traverse_rl.yml, the README).
env_id: WheelLeg/Traverse-v0
n_envs: 4
n_timesteps: 100000
policy: MlpPolicy
n_steps: 512            # per env: 2048 transitions per rollout
batch_size: 256
n_epochs: 5
gamma: 0.99
gae_lambda: 0.95
learning_rate: 3.0e-5
target_kl: 0.02
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[256, 256], vf=[128, 128]))"  # 256 wide: session 21, below
normalize: true         # VecNormalize on observations and rewards
env_kwargs:
  # the RL recipe's terms (traverse_rl.yml): what the critic learns; the held actor does not see them
  reward_weights: {speed_tracking: 3.0, yaw_rate_tracking: 1.5, effort: -0.5, action_rate: -0.5,
                   action_smoothness: -0.25, motor_power: -0.2, wheel_impact: -3.0, roll_pitch_rate: -0.1,
                   motor_saturation: -5.0, action_bound: -20.0, early_end: -1.0}
  action_filter_hz: 4.0   # the teacher's filter_hz
  randomize: true
# 200 k recorded teacher steps in the training envs (the env's own terrain curriculum moves their
# levels as the teacher crosses), 6 DAgger rounds of 100 k (the clone drives, the teacher labels;
# session 18: 2 of 50 k ended the bar episodes on level 5.39, 4 of 100 k on 5.99; session 21: 6 of
# 100 k with the 256-wide actor on 6.69, 6.84 and 6.85 from seeds 1000, 2000 and 3000, with the
# 128-wide one on 5.95, 5.69 and 5.89), the actor held past n_timesteps
warm_start: {policy: terrain_drive, steps: 200000, epochs: 20, log_std: -2.3, critic_steps: 100000,
             dagger_rounds: 6, dagger_steps: 100000}
caps: null
regularisation_ramp: null
curriculum: null        # the terrain curriculum is the env's own; the training logs its mean level
eval_freq: 50000        # environment steps between evaluations
eval_episodes: 10
checkpoint_freq: 50000
