# Session 29: session 29's map window (value_box) as a correction added to stage 11's head
# (value_box_hidden: len_head stays stage 11's head on h, len_head_box over [h, ray / axis-line
# features, window] starts at zero), both trained alone on stage 11's frozen trunk (runs/vbs) on the
# corpus and the second round's beam states. Measured, not shipped (models/MODEL_CARD.md step 20):
# the detours' error unchanged, tuning corpora unchanged.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3,
        value_box: [9, 9], value_box_margin: 1, value_pool: 2, value_box_hidden: 256}
train: {seed: 36, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 3.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/vbs/checkpoint.pt, train_only: [len_head],
        dagger_sets: [data/beamstates-s0-r2]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
