# Value on the beam's own states, trunk included (session 27; models/MODEL_CARD.md step 18): stage 10
# (`runs/s10`, its weights back from the shipped graph) one epoch on the corpus with the beam-state
# records of 2,000 train requests as value-only states (`value_only_sets`: they count for L_len alone,
# the policy terms see the corpus only). value_beamstates.yaml trained the head alone on 6,000
# requests' states: its error there fell (MAE 3.26 -> 2.05 steps-equivalent) and the beam gained
# little, so here the trunk may learn what the head needs (it did not: model card, step 18).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 31, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/s10/checkpoint.pt,
        value_only_sets: [data/beamstates-s0-2k]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
