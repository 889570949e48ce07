# Capacity probe (session 25; models/MODEL_CARD.md): stage 10 (runs/s10, from the shipped graph with
# `pathformer import-onnx`) grown to 3 blocks, the third starting at zero residual output (so step
# 0 computes stage 10's function), one epoch on the corpus and the seed-5 and seed-6 corpora of
# value_turns_hard1.yaml (15,000 trajectories each).
model: {d_model: 128, n_layers: 3, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 27, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 2.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/s10/checkpoint.pt, init_blocks: [0, 1, -1],
        extra_corpora: [data/hard-s5, data/hard-s6]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
