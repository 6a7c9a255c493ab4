# TD3 (stable-baselines3, Fujimoto et al. 2018) landing-site guidance on EntryGuidanceRange-v1:
# the env, shaping, settings and selection of sac_range_v1.yaml (issue 12: an off-policy
# variant with a deterministic actor). Model selection on v1_selection_100 only.
kind: train
name: td3_range_v1
algo: td3
env: ../env/entry_guidance_range_v1_predicted.yaml
n_envs: 8
n_timesteps: 400000                   # SAC reached p95 9.2-14.6 km at 400k (README)
seed: 0
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0, clip_reward: 10.0}
off_policy:
  learning_rate: 3.0e-4
  buffer_size: 600000
  learning_starts: 10000
  batch_size: 256
  tau: 0.005
  gamma: 0.999
  train_freq: 1                       # every vector step (8 frames)
  gradient_steps: 2                   # one gradient step per 4 frames
  net_arch: [256, 256]
  activation: relu
  action_noise_std: 0.1               # Gaussian exploration on the [-1, 1] action: 18 deg of bank
eval:
  cases: v1_selection_100
  n_cases: 100
  every_timesteps: 100000
  select: J_mean
shaping:
  weight: 1.0
  cap_km: 100.0
checkpoint_every_timesteps: 200000
