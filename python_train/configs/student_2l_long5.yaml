# The student, a second DAgger round: student_2l_long4.yaml's run (best.pt) trained 1 more epoch with
# a fresh cosine schedule on the corpus, the student's first DAgger records, a DAgger round of
# student_2l_long4.yaml's own rollouts (`pathformer dagger --model <its export> --corpus
# data/corpus-53755-s0 --out data/s2l4-dagger-r1 --limit 24000 --seed 5 --workers 2`) and six
# generated corpora of disjoint scenes (seeds 1-6, 53,755 trajectories each).
# Seeds 7 and 21 (decoder tuning), 11 (test_shipped_model) and 97 (pathformer_bench) are never trained on.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal}
train: {seed: 5, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.5e-4, min_lr: 1.0e-5,
        warmup_steps: 50, weight_decay: 0.01, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 75, threads: 2, init_from: runs/s2l-long4/best.pt,
        extra_corpora: [data/corpus-53755-s1, data/corpus-53755-s2, data/corpus-53755-s3, data/corpus-53755-s4,
                        data/corpus-53755-s5, data/corpus-53755-s6],
        dagger_sets: [data/s2ln-dagger-r1, data/s2l4-dagger-r1]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
