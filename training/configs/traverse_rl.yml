# Traverse's RL recipe (RL Zoo keys): PPO from the command drive's clone, with CAPS's bound loss and a
# cost ramp. Train it with --config training/configs/traverse_rl.yml; the default, traverse.yml, is
# the held clone of scripted:terrain_drive. Override with --set key=value.
env_id: WheelLeg/Traverse-v0
n_envs: 4
n_timesteps: 10000000
policy: MlpPolicy
n_steps: 512            # per env: 2048 transitions per rollout
batch_size: 256
n_epochs: 5
gamma: 0.99
gae_lambda: 0.95
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
normalize: true         # VecNormalize on observations and rewards
env_kwargs:
  # deployable motion: the velocity-tracking terms of the task (its defaults), effort, energy,
  # impact, saturation and smoothness charges (signed weights, per second) as for Turn, and a
  # randomised robot and world every episode; no success bonus (the crossing is what the
  # evaluation measures, not what the training pays)
  # Tracking at three times the task's defaults, so that it outweighs the charges (legged_gym's
  # balance): at the defaults (1, 0.5) the baseline on level 5 earned 21 in tracking and paid 10 for
  # its motors at the envelope (docs/reward_components.py, 3 episodes), and runs/traverse_s0 (1.2 M
  # steps) learned to cut the charge to 0.4 by crossing less (tracking 16.6). Measured with these
  # weights (runs/traverse_s1, 1.05 M steps): the same collapse, sooner. The workers' mean level
  # fell from 4-7 to 0 by 0.68 M steps, while from 0.7 M its episodes ran their full 20 s without
  # a fall. Its 1.0 M checkpoint crossed no level-0 tile (3 episodes: speed error 0.42 m/s rms,
  # yaw-rate error 0.84 rad/s rms, about the yaw command's own spread): it stays up and earns part
  # of the tracking (exp(-err² / 0.25) pays 37 % of the speed term at 0.5 m/s off), not what
  # crossing would
  reward_weights: {speed_tracking: 3.0, yaw_rate_tracking: 1.5, effort: -0.5, action_rate: -0.5,
                   action_smoothness: -0.25, motor_power: -0.2, wheel_impact: -3.0, roll_pitch_rate: -0.1,
                   motor_saturation: -5.0, action_bound: -20.0, early_end: -1.0}
  # a 4 Hz low-pass between policy and robot (it also low-passes the exploration noise; see turn.yml)
  action_filter_hz: 4.0
  randomize: true
# PPO from a clone of the scripted baseline (training/warm_start.py): from a random policy, PPO
# was still on level 0 after 1.9 M steps (0.6.0, runs/traverse_s0_scratch), its return at -30 to
# -70 dominated by the costs of its jerky early legs, while the baseline (legs at the stance,
# wheels and steering on the command) earns a positive return on level 0 and crosses most of
# the map. 100 k recorded steps, the actor held while the critic learns the clone's returns for
# 200 k, the clone's noise at std 0.05 (exp(-3)). At the std 0.2 of earlier runs the noise, not the
# mean, was what the charges saw: the clone on level 5 was at the envelope in 96 % of its steps with
# it, 18 % without, 22 % at std 0.05 (docs/noise_cost.py, the README), and the workers' mean level
# fell from 5-7 to 0 by 0.7 M steps (runs/traverse_s1); at std 0.05 (runs/traverse_s2, the same
# seed) it stayed at 1.5-7.5 over 0.6-1.0 M steps, 5.2 on average (s1: 0.25), the return 33.6 on
# average (s1: 10.6; both over the rollouts logged in progress.csv)
warm_start: {policy: command_drive, steps: 100000, epochs: 10, log_std: -3.0, critic_steps: 200000}
# PPO from the clone drifted off it once the actor was free (runs/traverse_ws1, lr 3e-4, no
# CAPS): the workers' mean level fell from about 5 at 0.25 M steps to 0.25 at 0.6 M, its swings
# grew from the baseline's mean |a| 0.45 to 0.8, and a RUPU drive was at its envelope in 27 % of
# the steps (the baseline: 9 % at most). So a third of the learning rate, and CAPS's bound loss
# (training/caps.py) on the mean action's excess over 0.9; CAPS's smoothness losses stay off
learning_rate: 1.0e-4
caps: {temporal: 0.0, spatial: 0.0, sigma: 0.05, bound: 5.0, bound_at: 0.9}
# the cost curriculum: the regularisation terms at 10 % of their weights at the start, rising
# linearly to the full weights at 2.0 M steps
regularisation_ramp: {start: 0.1, steps: 2000000}
# the terrain curriculum is the env's own (legged_gym's rule, per env: envs/tasks/traverse.py);
# the training logs its level as curriculum/terrain_level_mean and keeps it in its checkpoints
curriculum: null
eval_freq: 100000       # environment steps between evaluations
eval_episodes: 10
checkpoint_freq: 200000
