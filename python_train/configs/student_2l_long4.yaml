# The student, more data: student_2l_long.yaml's run (best.pt) trained 2 more epochs with a fresh
# cosine schedule on the corpus, the student's DAgger records and four generated corpora of disjoint
# scenes (seeds 1-4, 53,755 trajectories each:
# `pathformer corpus --n 53755 --seed S --workers 2 --out data/corpus-53755-sS`).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal}
train: {seed: 0, epochs: 2, batch_packs: 6, max_pack_tokens: 512, lr: 1.5e-4, min_lr: 1.0e-5,
        warmup_steps: 50, weight_decay: 0.01, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 85, threads: 2, init_from: runs/s2l-long/best.pt,
        extra_corpora: [data/corpus-53755-s1, data/corpus-53755-s2, data/corpus-53755-s3, data/corpus-53755-s4],
        dagger_sets: [data/s2ln-dagger-r1]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
