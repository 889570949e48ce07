# Hard-example fine-tune (session 25; models/MODEL_CARD.md): stage 10 (runs/s10, from the shipped
# graph with `pathformer import-onnx`) one epoch on the corpus, two generated corpora (seeds 5, 6,
# 15,000 trajectories each; stage 5 saw the 53,755-trajectory corpora of those seeds, so scenes
# may repeat; not tuning or test seeds) and, three more times each, the trajectories of
# those two corpora that stage 10's beam-5 decode did not reproduce exactly (data/hard-s5-miss,
# data/hard-s6-miss: `pathformer misses --write-corpus`). Oversampling the beam's misses weights
# the cross-entropy of the trajectories where the beam loses the expert's path four times.
# Measured, not shipped (beam gains on one tuning corpus only, greedy worse on D1).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 26, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 1, init_from: runs/s10/checkpoint.pt,
        extra_corpora: [data/hard-s5, data/hard-s6, data/hard-s5-miss, data/hard-s6-miss,
                        data/hard-s5-miss, data/hard-s6-miss, data/hard-s5-miss, data/hard-s6-miss]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
