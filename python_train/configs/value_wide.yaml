# Session 28, measured, not shipped (models/MODEL_CARD.md step 19): a wider value head (1,024
# hidden, fresh) on stage 11's frozen trunk (runs/vbs), trained alone on the corpus and the second
# round's beam states: does capacity fix the head's misses on large detours? (It did not.)
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 1024,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 34, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-3, min_lr: 1.0e-5,
        warmup_steps: 200, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/vbs/checkpoint.pt, train_only: [len_head],
        dagger_sets: [data/beamstates-s0-r2]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
