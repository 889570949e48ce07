# Reference for the ablations: the 4-layer teacher's model and loss (default.yaml), 1 epoch.
model: {d_model: 128, n_layers: 4, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: true}
train: {seed: 0, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-3, min_lr: 5.0e-5,
        warmup_steps: 200, weight_decay: 0.01, grad_clip: 1.0, eval_every: 200, val_packs: 96,
        max_minutes: 0, threads: 2}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1}
