# PPO hyperparameters for WheelLeg/StepClimb-v0 (RL Zoo keys). Override with --set key=value.
env_id: WheelLeg/StepClimb-v0
n_envs: 4
# the whole run holds the actor at its clone of the scripted gentle climb (warm_start below), as
# Turn's does: from a random policy, PPO learned only hasty climbs on momentum (0.6's shipped
# policy and every run since: runs/sc6-sc32, the measurements in git history of this file and in
# the README); the critic trained on the clone's returns is there for a fine-tune that holds it
# (--resume with a larger n_timesteps)
n_timesteps: 100000
policy: MlpPolicy
n_steps: 512            # per env: 2048 transitions per rollout
batch_size: 256
n_epochs: 5
gamma: 0.99
gae_lambda: 0.95
# for a fine-tune: Turn's (a tenth of SB3's step, SB3's early stop past KL 0.03)
learning_rate: 3.0e-5
target_kl: 0.02
clip_range: 0.2
ent_coef: 0.0
vf_coef: 0.5
max_grad_norm: 0.5
policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
normalize: true         # VecNormalize on observations and rewards
env_kwargs:
  # 1 to 2 wheel radii, the bar's height at the top: cloned over 0.05-0.20 m (the script climbs
  # every height; below 0.12 m it rolls up) the clone climbed 0.20 m in 32 of 100 nominal episodes
  # (runs/sc_s15c); at 0.20 m alone in 100 of 100, but no other height (runs/sc_s15d); over
  # 0.15-0.20 m, the script's climbs alone, 99 of 100 at 0.20 m, 43 of 50 at 0.15 m and 37 of 50
  # at 0.10 m (runs/sc_s16a); over 0.10-0.20 m, a few rolls among the climbs, 97 of 100 at 0.20 m
  # and 50 of 50 at 0.10 m and at 0.15 m (runs/sc_s17a, this config; README, Shipped policies)
  step_height_range: [0.10, 0.20]
  # deployable motion: a once-only success bonus, effort, energy, impact, saturation and
  # smoothness charges (signed weights, per second), and a randomised robot and world every
  # episode. These are the weights the RL runs trained with (their trials of peak charges, cost
  # ramps and CAPS are in this file's git history); the held clone's critic learns their returns.
  reward_weights: {success: 10.0, effort: -0.5, action_rate: -0.5, action_smoothness: -0.25,
                   motor_power: -0.2, wheel_impact: -3.0, roll_pitch_rate: -0.5, motor_saturation: -5.0,
                   action_bound: -20.0, early_end: -6.0}
  # a 4 Hz low-pass between policy and robot (as Turn's and Traverse's): without it the exploration
  # noise (white, 50 Hz, std 0.19 at the end of 0.6's run) put a leg motor at its envelope in 99.9 %
  # of the training's steps, 2.4 % with the mean action (docs/noise_cost.py), so the envelope
  # charge the training paid was the noise's
  action_filter_hz: 4.0
  # the episode ends at success, as Turn's: running on, 0.6's policy spun on the top after its
  # climb and the whole-episode means diluted the climb's motion (docs/phase_metrics.py)
  end_on_success: true
  randomize: true
# Warm start (training/warm_start.py): PPO starts from a clone of the scripted gentle climb
# (wheelleg.policies.scripted.GentleClimb: the front wheels lifted over one at a time, the trunk
# riding the step's corner while the rear ones are lifted, slowly; it meets every StepClimb bar at
# 0.20 m over 100 episodes, nominal and randomised: README, Scripted baselines). DAgger rounds
# (the clone drives, the script labels, refit on all): a clone fitted on the script's states alone
# drifts off them and climbed 10 of 30 (runs/sc_gc2); the script's phases have hysteresis so that
# a clone's small errors move it on (runs/sc_gc3-sc_gc5, without it: 0 of 30). The noise and the
# critic's steps are Turn's.
warm_start: {policy: gentle_climb, steps: 150000, epochs: 20, log_std: -2.3, critic_steps: 100000,
             dagger_rounds: 2, dagger_steps: 50000}
# no CAPS, cost curriculum or height curriculum: the actor is held at a clone of a gentle climb
# of every height, charged in full from the start
caps: null
regularisation_ramp: null
curriculum: null
eval_freq: 50000        # environment steps between evaluations
eval_episodes: 20
checkpoint_freq: 100000
