# Stage 8: the coarse-patch model of `student_2l_coarse.yaml` (its run runs/s2l-coarse, best.pt) for
# one more epoch on the corpus and four fresh generated corpora of disjoint scenes (seeds 5, 6, 8, 9:
# `pathformer corpus --n 53755 --seed S --workers 2 --out data/corpus-53755-sS`), a lower peak
# learning rate (the run continues a trained model). Why: stage 5 -> 7 (one epoch on seeds 1-4) moved
# D1 beam-5 stepwise 0.9582 -> 0.9631 and the coarse patch a further +0.0025; the policy, not the
# beam's selection, loses the expert's prefix (README, #3 diagnosis), and it still improves with data.
# Seeds 7 (tuning), 11 (test_shipped_model) and 97 (pathformer_bench) are never trained on.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 20, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.01, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 0, threads: 1, init_from: runs/s2l-coarse/best.pt,
        extra_corpora: [data/corpus-53755-s5, data/corpus-53755-s6, data/corpus-53755-s8, data/corpus-53755-s9]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
