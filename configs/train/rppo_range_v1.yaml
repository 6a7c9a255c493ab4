# RecurrentPPO (sb3-contrib) landing-site guidance on EntryGuidanceRange-v1: the same env,
# shaping and selection as ppo_range_v1.yaml, with an LSTM to filter the noisy navigation
# (issue 12's "RecurrentPPO" variant). Model selection on v1_selection_100 only.
kind: train
name: rppo_range_v1
algo: recurrent_ppo
env: ../env/entry_guidance_range_v1_predicted.yaml
n_envs: 8
n_timesteps: 600000                   # fits about 25 min of one shared core (see README)
seed: 0
torch_threads: 1
normalize: {obs: true, reward: true, clip_obs: 10.0, clip_reward: 10.0}
ppo:
  learning_rate: 3.0e-4
  n_steps: 256
  batch_size: 512
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.98
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  net_arch: [64, 64]
  activation: tanh
  log_std_init: -1.0
lstm:
  lstm_hidden_size: 64
  n_lstm_layers: 1
  shared_lstm: false
  enable_critic_lstm: true
eval:
  cases: v1_selection_100
  n_cases: 100
  every_timesteps: 100000
  select: J_mean
shaping:
  weight: 1.0
  cap_km: 100.0
checkpoint_every_timesteps: 200000
