# StepClimb from a random policy with PPO: the recipe of 0.6's shipped policy and of the RL runs
# (runs/sc6-sc32), kept for RL research and for the trainer's tests (its height curriculum, cost
# ramp and CAPS at work). It climbs 0.20 m, but on its momentum: no run passed the trunk-rate,
# saturation and wheel-impact bars (README, Shipped policies). The shipped policy comes from
# training/configs/step_climb.yml, a held clone of the scripted gentle climb.
#   python -m wheelleg.training.train --task step_climb --config training/configs/step_climb_rl.yml
env_id: WheelLeg/StepClimb-v0
n_envs: 4
n_timesteps: 3000000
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
  # deployable motion: a small once-only success bonus (the episode runs on after success),
  # effort, energy, impact, saturation and smoothness charges (signed weights, per second),
  # and a randomised robot and world every episode; CAPS (below) smooths the policy's mean action.
  # The bars on wheel impacts and trunk rates are peaks, which per-second charges barely see; ten
  # times the impact charge, four times the rate's and twice the saturation's (-30, -2, -10) made
  # no success in 0.5 M steps, its return falling with the cost ramp (runs/sc7, 0.6.0). Charges on
  # the peaks from the start fared no better: roll_pitch_excess (the trunk rate's excess over a
  # limit) at -10 over 1.5 rad/s, with CAPS's bound loss (below) at 5 or the env's action_bound at
  # -200 over 0.9, and at -2 over 1.8 with the bound loss at 0.5: no step above 0.10-0.12 m in
  # 0.5-0.7 M steps, three times (runs/sc8, sc9, sc10; these weights: 0.15 m at 0.55 M)
  # Charged only once the skill is learned (roll_pitch_excess -20 over 1.6 rad/s, held at 0 until
  # 1.5 M steps by regularisation_ramp.after), on 0.6's env (runs/sc12) the run met every other bar
  # at 2.4 M steps, but by parking its belly on the step after its success (two diagonal wheels
  # lifted, 7 s an episode); its trunk's peak, 2.3-2.55 rad/s, was the tip onto the belly, the
  # climb's own 1.8-2.3. The trunk on the step's top is now a fall (envs/tasks/step_climb.py), and
  # there the same late charge undid the climb: 47 % of the training episodes succeeded at 1.6 M
  # steps, 5 % at 1.9 M (runs/sc14, the curriculum at 0.14 m). So no peak charge.
  reward_weights: {success: 10.0, effort: -0.5, action_rate: -0.5, action_smoothness: -0.25,
                   motor_power: -0.2, wheel_impact: -3.0, roll_pitch_rate: -0.5, motor_saturation: -5.0,
                   action_bound: -20.0, early_end: -6.0}
  # a 4 Hz low-pass between policy and robot (as Turn's and Traverse's): without it the exploration
  # noise (white, 50 Hz, std 0.19 at the end of 0.6's run) put a leg motor at its envelope in 99.9 %
  # of the training's steps, 2.4 % with the mean action (docs/noise_cost.py), so the envelope
  # charge the training paid was the noise's
  action_filter_hz: 4.0
  # the episode ends at success, as Turn's: running on for the rest of its 10 s, 0.6's policy spun
  # on the top on two diagonal wheels after its climb, and the whole-episode means diluted a climb
  # at the envelope in 9.6 % of its steps to 2.5 % (docs/phase_metrics.py); with the filter and
  # running on (runs/sc18) the policy wandered off the top after climbing and the curriculum stood
  # at 0.16-0.18 m over 0.6-1.4 M steps, where ending at success (runs/sc19, the same seed)
  # reached its top, 0.22 m, by 0.4 M steps, and every checkpoint from 0.4 M to 2.0 M climbed 0.20 m
  # in 10 of 10 episodes (python -m wheelleg.training.bars runs/sc19 --checkpoints --episodes 10).
  # But the climb is hasty (the charges stop at the end): a leg motor at its envelope in 21-52 % of
  # the steps, the trunk at 2.3-3.5 rad/s, and from 0.9 M 6-20 % of the entries saturated; three
  # times the envelope and trunk-rate charges and twice the impact one (runs/sc20) made it no
  # gentler (1.1 M steps: trunk 4.3 rad/s, envelope 26 %). No checkpoint passed every bar. The
  # final policy (3 M steps, 64 minutes, python -m wheelleg.training.bars runs/sc19 --episodes 100
  # --seed 1000, and with --randomize): success 100 % nominal and 100 % randomised (0.6's: 99 %, 67 %),
  # but the trunk at 2.99 rad/s, the envelope in 8.4 % of the steps, 14.7 % of the entries saturated
  # and wheels at 2.10 / 4.09 weights: 4 of 9 nominal bars. A third of the success bonus (3,
  # runs/sc21), in case the bonus's discount paid for the haste: harsher, not gentler (1.0 M steps,
  # 10 episodes: trunk 4.45 rad/s, envelope 29.5 %, wheels 3.11 / 4.13; sc19 at 1.0 M: 2.32, 26.8 %,
  # 2.26 / 2.85)
  end_on_success: true
  randomize: true
# CAPS temporal and spatial losses on the mean action (training/caps.py); null: plain PPO. Its
# bound loss (on the mean's excess over 0.9) is off: from 1.5 M steps on (bound 0.5) it took the
# climb of 0.20 m from 100 % of 20 episodes at 1.5 M to 0 % of 100 at 3 M (runs/sc11). That run
# saturated at most 0.6 % of its action entries at any checkpoint, bound or not, where 0.6's shipped
# policy (runs/sc6, these settings) held two entries at +-1 (17 %): the held posture is one run's
# No symmetry loss (training/caps.py): StepClimb starts mirror-symmetric, and a policy that is its
# own mirror image keeps a symmetric start symmetric, so it must lift both front wheels at once;
# with caps.symmetry 0.5 (runs/sc15) the run had no success in 0.35 M steps, where without it
# (runs/sc14, the same seed) 25 % of the training episodes succeeded at 0.4 M
caps: {temporal: 0.05, spatial: 0.02, sigma: 0.05}
# the cost curriculum: the regularisation terms and CAPS at 10 % of their weights at the start,
# rising linearly to the full weights at 1.2 M steps (charged in full from the start, the policy
# learned to stand still: 0 successes in 450 k steps)
regularisation_ramp: {start: 0.1, steps: 1200000}
# raise the upper step height while the recent success rate is high
curriculum:
  success_threshold: 0.7
  window: 100           # episodes
  increment: 0.01       # m added to the upper bound per promotion
  max_height: 0.22      # m
eval_freq: 50000        # environment steps between evaluations
eval_episodes: 20
checkpoint_freq: 100000
