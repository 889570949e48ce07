# DAgger round 3 (models/MODEL_CARD.md): the round-2 model (runs/dagger-r2/checkpoint.pt)
# fine-tuned on the corpus plus all three rounds' records (round 3: the round-2 model's own greedy
# rollouts on another 24,000 train requests, `pathformer dagger ... --seed 2 --out data/dagger-r3`).
model: {d_model: 128, n_layers: 4, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: true}
train: {seed: 0, epochs: 2, batch_packs: 6, max_pack_tokens: 512, lr: 1.5e-4, min_lr: 1.0e-5,
        warmup_steps: 50, weight_decay: 0.01, grad_clip: 1.0, eval_every: 200, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/dagger-r2/checkpoint.pt,
        dagger_sets: [data/dagger-r1, data/dagger-r2, data/dagger-r3]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1}
