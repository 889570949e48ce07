# The student with a coarse occupancy patch: student_2l_long5.yaml's weights (from its export with
# `pathformer import-onnx`) plus a 7 x 7 x 5 patch of 3 x 3 x 3-cell blocks (blocked fraction),
# +-10 cells across and +-7 up and down around the step's cell, projected from zero (the model
# starts as the function it was), then 1 epoch on the corpus and the generated corpora of seeds 1-4.
# Why: on the seed-7 tuning corpus every beam-5 miss was the expert's prefix falling out of the beam,
# most within the first 10 steps where the expert's route turns on obstacles beyond the 9 x 9 x 7
# patch. Seeds 7 and 21 (tuning), 11 (test_shipped_model) and 97 (pathformer_bench) are never trained on.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 19, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.5e-4, min_lr: 1.0e-5,
        warmup_steps: 200, weight_decay: 0.01, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 0, threads: 1, init_from: runs/s2l5/checkpoint.pt,
        extra_corpora: [data/corpus-53755-s1, data/corpus-53755-s2, data/corpus-53755-s3, data/corpus-53755-s4]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
