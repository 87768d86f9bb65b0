# PPO hyperparameters for WheelLeg/Turn-v0 (RL Zoo keys). Override with --set key=value.
env_id: WheelLeg/Turn-v0
n_envs: 4
n_timesteps: 2600000
policy: MlpPolicy
n_steps: 512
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
normalize: true
env_kwargs:
  # deployable motion: effort, energy, impact, saturation and smoothness charges (signed weights,
  # per second), yaw rate above max_yaw_rate charged, and a randomised robot and world every episode;
  # the 4 Hz filter (below) smooths what the robot gets.
  # Turn ends at success (end_on_success): with the episode running its 15 s on, a policy that
  # learns to steer wanders first, and drift charged for the rest of the episode (-600 an episode
  # at 200 k steps) taught it nothing but to sit still (0-2 % of the turns in 450 k steps, three
  # tries). The haste a terminal bonus pays for is held back here by the charge on yaw rate above
  # the 1.5 rad/s pace: 2 s at 1 rad/s too fast costs 8, more than arriving 1 s sooner earns.
  end_on_success: true
  reward_weights: {success: 10.0, effort: -0.5, action_rate: -0.5, action_smoothness: -0.25,
                   motor_power: -0.2, wheel_impact: -6.0, roll_pitch_rate: -0.1, motor_saturation: -5.0,
                   action_bound: -20.0, early_end: -1.0, yaw_rate_excess: -4.0}
  # a 4 Hz low-pass between policy and robot: it also low-passes the exploration noise, and without
  # it PPO took 450 k steps to make 4 % of its turns (white noise at 50 Hz steers nowhere)
  action_filter_hz: 4.0
  randomize: true
# CAPS (training/caps.py) only after 1.6 M steps, by measurement: from the start (temporal 0.05,
# spatial 0.02, with the filter, same seed) it made 9 % of the training turns at 300 k steps and
# plain PPO 53 %, but plain PPO's turns at 1 M steps were bang-bang; so learn the task first, then
# polish the motion with CAPS for the last 0.6 M steps (at temporal 0.1, spatial 0.05 the polish
# undid the skill: 100 % of the training turns at 1.6 M steps, 5 % at 1.9 M). On 0.6's robot
# (runs/tu9*, the same seed): 0.03 / 0.015 from 1.4 M took the training turns from 97 % to 1 % in
# 0.3 M steps, 0.02 / 0.01 to 80 % in 0.2 M; 0.01 / 0.005 from 1.5 M held 100 %
# No symmetry loss (caps.symmetry, training/caps.py: a left turn the mirror image of a right one),
# by measurement, though 0.6's policy, trained without it, turned left at 1.1 rad/s and right at
# 0.39, and every failure was a right turn (seeds 1000-1011: 4 of 6 right turns failed, no left
# one). From the start (0.5, runs/tu11) it made no turn in 0.65 M steps, where 0.6's run (runs/tu9,
# the same seed) made 22 % of them at 0.6 M: its policy turned the commanded way, both ways alike,
# by 0.07 rad, and drifted 0.37 m off. From 1.0 M steps (0.2, runs/tu12) it took the training
# turns from 37 % to 0 % in 0.2 M steps. No bound loss either: 0.6's policy holds its steering lock
# at +-1 in 28 % of the action entries, its mean far past the clip (the loss, 2.0 on the excess
# over 0.95 from 1.8 M steps, read 2-9: means of 2-3), and pulling them in took the training turns
# from 95 % at 1.8 M steps to 42 % at 1.85 M and 0 % from 2.45 M (runs/tu13: runs/tu12's plain-PPO
# 1.0 M checkpoint resumed without the symmetry loss; 0.6's run held 86-90 % through this stage).
# Without it, from tu13's 1.8 M checkpoint (runs/tu14, 2.6 M steps): 92-98 % of the training turns
# held, and 100 episodes gave 98 % success on a 0.043 m radius, but 20.7 % of the steps at the
# envelope and 34 % of the entries saturated
caps: {temporal: 0.01, spatial: 0.005, sigma: 0.05, after: 1400000}
# the last stage of 0.6's three (one command now): from 1.8 M steps the pace slowed to 0.8 rad/s and
# a leg motor at its envelope charged twice as much; its turns then put the wheels down gently (1.1
# weights), at the envelope in 2 % of the steps. From the start, these settings made no turn in
# 0.28 M steps (runs/tu10, its return falling from -128 to -190)
env_schedule:
  1800000: {max_yaw_rate: 0.8, reward_weights: {motor_saturation: -10.0}}
# the cost curriculum: the regularisation terms at 10 % of their weights at the start,
# rising linearly to the full weights at 1.0 M steps (charged in full from the start, the policy
# learned to stand still: 0 successes in 450 k steps)
regularisation_ramp: {start: 0.1, steps: 1000000}
curriculum: null
eval_freq: 50000
eval_episodes: 20
checkpoint_freq: 100000
