# Depth2Ray on a laptop CPU: 128 worlds and 60 k samples (the GPU config's 2048 worlds collect 200 k).
base: train_depth2ray.yaml
env:
  num_envs: 128
data:
  num_samples: 60000              # 128 worlds x ~470 refreshes (~2350 env steps)
train:
  epochs: 12
