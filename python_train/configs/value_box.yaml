# Session 29: the value head with its own view of the map between the cell and its sub-goal
# (ModelConfig.value_box: 9 x 9 columns of 6 x 6 cells from the cell's toward the goal, every coarse
# z layer, with the ray / axis-line features and h), fresh, on stage 11's frozen trunk
# (runs/vbs), trained alone on the corpus and both rounds' beam states. Measured, not shipped
# (models/MODEL_CARD.md step 20): less error on large detours, more elsewhere; tuning corpora unchanged.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 512,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3,
        value_box: [9, 9], value_box_margin: 1, value_pool: 2}
train: {seed: 35, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-3, min_lr: 1.0e-5,
        warmup_steps: 200, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/vbs/checkpoint.pt, train_only: [len_head],
        dagger_sets: [data/beamstates-s0, data/beamstates-s0-r2]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
