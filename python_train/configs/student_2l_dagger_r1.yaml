# The student, DAgger: student_2l.yaml's run (best.pt) fine-tuned on the corpus plus the
# expert-labelled states of its own greedy rollouts (`pathformer dagger`, 24,000 train requests).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal}
train: {seed: 0, epochs: 2, batch_packs: 6, max_pack_tokens: 512, lr: 3.0e-4, min_lr: 2.0e-5,
        warmup_steps: 50, weight_decay: 0.01, grad_clip: 1.0, eval_every: 200, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/s2ln/best.pt, dagger_sets: [data/s2ln-dagger-r1]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
