# Stage 10 distilled into itself (session 26; models/MODEL_CARD.md): value_turns_joint5.yaml's epoch
# (stage 10 one more epoch on the corpus and the seed-3 and seed-4 corpora, which was a plateau)
# with stage 10's own masked move distribution as a further loss term (distill_weight 1, T 1).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 26, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/s10/checkpoint.pt,
        distill_from: runs/s10/checkpoint.pt, distill_weight: 1.0, distill_temperature: 1.0,
        extra_corpora: [data/corpus-53755-s3, data/corpus-53755-s4]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
