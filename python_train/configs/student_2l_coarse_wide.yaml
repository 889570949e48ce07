# The coarse-window ablation (session 21, measured, not shipped): student_2l_coarse.yaml (stage 7c's
# recipe: stage 5's weights, 1 epoch on the corpus and seeds 1-4, the coarse projection from zero)
# with an 11 x 11 x 7 window of 3 x 3 x 3-cell blocks (+-16 cells across, +-10 up and down) instead
# of 7 x 7 x 5: does more of the scene around the step, at coarse resolution, help the policy where
# the expert's route turns on obstacles beyond the window (README)? Same seed and data as stage 7c.
# Seeds 7 (tuning), 11 (test_shipped_model), 21 (tuning, session 21) and 97 (pathformer_bench) are
# never trained on.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, coarse_patch: [5, 5, 3], coarse_block: 3}
train: {seed: 19, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.5e-4, min_lr: 1.0e-5,
        warmup_steps: 200, weight_decay: 0.01, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 0, threads: 1, init_from: runs/s2l5/checkpoint.pt,
        extra_corpora: [data/corpus-53755-s1, data/corpus-53755-s2, data/corpus-53755-s3, data/corpus-53755-s4]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
