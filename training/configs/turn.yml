# PPO hyperparameters for WheelLeg/Turn-v0 (RL Zoo keys). Override with --set key=value.
env_id: WheelLeg/Turn-v0
n_envs: 4
n_timesteps: 2000000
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
env_kwargs: {}
curriculum: null
eval_freq: 50000
eval_episodes: 20
checkpoint_freq: 100000
