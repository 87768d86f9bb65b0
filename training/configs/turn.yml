# PPO hyperparameters for WheelLeg/Turn-v0 (RL Zoo keys). Override with --set key=value.
env_id: WheelLeg/Turn-v0
n_envs: 4
# the whole run holds the actor at its clone (warm_start.critic_steps below): PPO's fine-tuning
# undid the clone's turns in every try, its evaluation success from 0.95-1.0 to 0.1-0.45 within
# 0.2 M steps of moving the actor (runs/tu23: learning_rate 3e-4, the clone's std 0.05; runs/tu24:
# 3e-5 with target_kl 0.02, std 0.1), so the shipped policy is the clone, and the critic trained on
# its returns is there for a fine-tune that holds it (--resume with a larger n_timesteps)
n_timesteps: 100000
policy: MlpPolicy
n_steps: 512
batch_size: 256
n_epochs: 5
gamma: 0.99
gae_lambda: 0.95
# for a fine-tune: a tenth of StepClimb's step, and SB3's early stop past KL 0.03 (target_kl
# 0.02): at 3e-4 the first updates of the clone (std 0.05) moved it by an approximate KL of
# 0.16-0.27 each and took its training turns from 85 % to 45 % in 0.2 M steps (runs/tu23); at these
# settings the KL was 0.007-0.011, and the turns were lost all the same (runs/tu24)
learning_rate: 3.0e-5
target_kl: 0.02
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
# Warm start (training/warm_start.py): PPO starts from a clone of the scripted K-turn
# (wheelleg.policies.scripted.KTurn: four-wheel steer at 0.8 of the lock, shuttling forward and
# back with the steer reversed, which meets every nominal Turn bar over 100 episodes: README). From
# a random policy no run in sessions 6-11 reached the radius and motion bars together: the learned
# turns pivoted on flailing legs (0.6's shipped policy: 28 % of the entries at the steering lock,
# 80 % of the turns made; runs/tu14: a leg motor at its envelope in 21 % of the steps), and CAPS,
# bound or symmetry losses strong enough
# to calm them undid the turn (runs/tu9-tu19, the measurements in git history of this file). The
# clone's noise is std 0.1 (log_std -2.3), not Traverse's 0.05: the KL of a step of the mean grows
# as 1 / std², and at 0.05 (runs/tu23) the updates were the KL figures above.
# The critic learns the clone's returns for 100 k steps before the actor may move. The K-turn reads
# only exact parts of the observation: a first one that kept its direction in itself was cloned
# into a policy that guessed it from noisy velocities (28-40 % of the training turns, runs/tu22).
warm_start: {policy: k_turn, steps: 150000, epochs: 20, log_std: -2.3, critic_steps: 100000}
# no cost curriculum: it kept a random policy from learning to stand still, but a clone of a gentle
# turn is charged in full from the start, so that PPO has no cheap haste to learn first
regularisation_ramp: null
curriculum: null
eval_freq: 50000
eval_episodes: 20
checkpoint_freq: 100000
