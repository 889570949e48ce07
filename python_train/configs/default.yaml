# The 4-layer teacher, from scratch: 5 epochs on the corpus (`pathformer corpus --n 53755 --seed 0`).
# The shipped 2-layer model starts from its blocks (student_2l.yaml); the teacher itself is not shipped.
# Its chain: default.yaml -> dagger_r1.yaml -> dagger_r2.yaml -> value_head.yaml (docs/training.md).
model: {d_model: 128, n_layers: 4, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: true}
train: {seed: 0, epochs: 5, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-3, min_lr: 5.0e-5,
        warmup_steps: 200, weight_decay: 0.01, grad_clip: 1.0, eval_every: 200, val_packs: 96,
        max_minutes: 0, threads: 2}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1}
