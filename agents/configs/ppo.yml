# PPO hyperparameters per env id, in the RL Zoo's format (rl_zoo3 reads the same keys).
# Tracking trains on random smooth paths under the turbulent sea with the realistic plant
# (model mismatch, thrust lag, mocap noise), evaluated on the paper's square; the shipped
# tracking agents are this entry (with --env-kwargs form:expanded for the expanded one).
TransBoat/Tracking-v0:
  n_envs: 32
  n_timesteps: 2000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs: {trajectory: random, form: contracted, sea_state: turbulent, fidelity: realistic}
  eval_env_kwargs: {trajectory: square}
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  learning_rate: lin_3e-4
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

TransBoat/Docking-v0:
  n_envs: 32
  n_timesteps: 3000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs: {form: contracted}
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  learning_rate: lin_3e-4
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"

TransBoat/Bridge-v0:
  n_envs: 32
  n_timesteps: 10000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  env_kwargs: {form: free, n_blocks: 2}
  n_steps: 512
  batch_size: 2048
  n_epochs: 10
  learning_rate: lin_3e-4
  gamma: 0.995
  gae_lambda: 0.95
  ent_coef: 0.0
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-1.0)"
