# The 2-layer model, DAgger round 2 (models/MODEL_CARD.md): the previous stage fine-tuned on the
# corpus plus the expert-labelled states of its own greedy rollouts (`pathformer dagger`, rounds 1-2).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal}
train: {seed: 0, epochs: 2, batch_packs: 6, max_pack_tokens: 512, lr: 2.0e-4, min_lr: 1.0e-5,
        warmup_steps: 50, weight_decay: 0.01, grad_clip: 1.0, eval_every: 200, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/s2ln-dagger-r1/checkpoint.pt, dagger_sets: [data/s2ln-dagger-r1, data/s2ln-dagger-r2]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
