# Turn-aware value, step 2d (session 24; models/MODEL_CARD.md): step 2c (runs/vj4) trained
# one more epoch on the corpus and the seed-3 and seed-4 corpora, the same recipe otherwise.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 26, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 1, init_from: runs/vj4/checkpoint.pt,
        extra_corpora: [data/corpus-53755-s3, data/corpus-53755-s4]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
