# The 2-layer model, stage 7 (shipped since session 19; models/MODEL_CARD.md): the shipped stage-5
# weights back from the shipped file (`pathformer import-onnx models/pathformer.onnx --out
# runs/s2l5/checkpoint.pt`, before this stage's export replaced it) trained 1 more epoch, fresh
# cosine schedule, on the corpus and four generated corpora of disjoint scenes (seeds 1-4:
# `pathformer corpus --n 53755 --seed S --workers 2 --out data/corpus-53755-sS`), no DAgger sets.
# Also the control of `student_2l_coarse.yaml` (the same run with the coarse patch), run side by
# side with it, one thread each. Seeds 7 (tuning), 11 (test_shipped_model) and 97
# (pathformer_bench) are never trained on.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal}
train: {seed: 19, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.5e-4, min_lr: 1.0e-5,
        warmup_steps: 200, weight_decay: 0.01, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 0, threads: 1, init_from: runs/s2l5/checkpoint.pt,
        extra_corpora: [data/corpus-53755-s1, data/corpus-53755-s2, data/corpus-53755-s3, data/corpus-53755-s4]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
