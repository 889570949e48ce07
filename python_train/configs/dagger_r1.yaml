# The teacher, DAgger round 1: default.yaml's run (best.pt) fine-tuned on the corpus plus the
# expert-labelled states of its own greedy rollouts on 24,000 train requests (`pathformer dagger`).
# Same network; a short, low-LR schedule.
model: {d_model: 128, n_layers: 4, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: true}
train: {seed: 0, epochs: 2, batch_packs: 6, max_pack_tokens: 512, lr: 3.0e-4, min_lr: 2.0e-5,
        warmup_steps: 50, weight_decay: 0.01, grad_clip: 1.0, eval_every: 200, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/e5/best.pt, dagger_sets: [data/dagger-r1]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1}
