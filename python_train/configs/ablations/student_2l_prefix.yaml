# Ablation of the student's first step (student_2l.yaml): the same student keeping the 81-token
# scene prefix (its weights copied from the 4-layer teacher).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: true, value_hidden: 256,
        value_target: subgoal}
train: {seed: 0, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 3.0e-4, min_lr: 2.0e-5,
        warmup_steps: 50, weight_decay: 0.01, grad_clip: 1.0, eval_every: 200, val_packs: 96,
        max_minutes: 0, threads: 1, init_from: runs/shipped/checkpoint.pt, init_blocks: [0, 1]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
