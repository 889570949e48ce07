# A tiny configuration for tests: trains in seconds.
model: {d_model: 32, n_layers: 1, n_heads: 2, d_ff: 64}
train: {seed: 0, epochs: 1, batch_packs: 4, lr: 3.0e-3, warmup_steps: 5, eval_every: 20, val_packs: 8, threads: 1}
