# TD3 hyperparameters per env id, in the RL Zoo's format (rl_zoo3 reads the same keys).
TransBoat/Tracking-v0:
  n_envs: 8
  n_timesteps: 200000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_kwargs: {trajectory: random, form: contracted}
  eval_env_kwargs: {trajectory: square}
  noise_type: normal
  noise_std: 0.1
  learning_rate: 1e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  train_freq: 1
  gradient_steps: 2
  gamma: 0.98
  policy_kwargs: "dict(net_arch=[64, 64])"

TransBoat/Docking-v0:
  n_envs: 8
  n_timesteps: 300000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_kwargs: {form: contracted}
  noise_type: normal
  noise_std: 0.1
  learning_rate: 1e-3
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  policy_kwargs: "dict(net_arch=[64, 64])"

TransBoat/Bridge-v0:
  n_envs: 8
  n_timesteps: 1000000
  policy: MlpPolicy
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  env_kwargs: {form: free, n_blocks: 2}
  noise_type: normal
  noise_std: 0.1
  learning_rate: 1e-3
  buffer_size: 500000
  batch_size: 256
  learning_starts: 10000
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  policy_kwargs: "dict(net_arch=[128, 128])"
