# The teacher, DAgger round 2: dagger_r1.yaml's run fine-tuned on the corpus plus both rounds'
# records (round 2: that model's own greedy rollouts on another 24,000 train requests,
# `pathformer dagger ... --seed 1`).
model: {d_model: 128, n_layers: 4, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: true}
train: {seed: 0, epochs: 2, batch_packs: 6, max_pack_tokens: 512, lr: 2.0e-4, min_lr: 1.0e-5,
        warmup_steps: 50, weight_decay: 0.01, grad_clip: 1.0, eval_every: 200, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/dagger-r1/checkpoint.pt,
        dagger_sets: [data/dagger-r1, data/dagger-r2]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1}
