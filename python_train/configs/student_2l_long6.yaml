# The 2-layer model, stage 6 (measured on seed 7 in session 13 and not shipped: models/MODEL_CARD.md): stage 5
# (runs/s2l-long5/best.pt, student_2l_long5.yaml) trained 1 more epoch with a fresh cosine schedule
# on the corpus, the three DAgger sets (round 1 of the student, stage 4's rollouts and a new round
# of stage 5's own rollouts:
# `pathformer dagger --model runs/s2l-long5/model.onnx --corpus data/corpus-53755-s0
#  --out data/s2l5-dagger-r1 --limit 24000 --seed 6 --workers 2`) and six generated corpora of
# disjoint scenes (seeds 3-6, 8, 9, 53,755 trajectories each:
# `pathformer corpus --n 53755 --seed S --workers 2 --out data/corpus-53755-sS`; seeds 8, 9 new,
# in place of 1, 2).
# Seeds 7 (tuning), 11 (test_shipped_model) and 97 (pathformer_bench) are never trained on.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal}
train: {seed: 6, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-4, min_lr: 1.0e-5,
        warmup_steps: 50, weight_decay: 0.01, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 180, threads: 2, init_from: runs/s2l-long5/best.pt,
        extra_corpora: [data/corpus-53755-s3, data/corpus-53755-s4, data/corpus-53755-s5, data/corpus-53755-s6,
                        data/corpus-53755-s8, data/corpus-53755-s9],
        dagger_sets: [data/s2ln-dagger-r1, data/s2l4-dagger-r1, data/s2l5-dagger-r1]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
