# Capacity experiment (session 14): stage 5 (runs/s2l-long5/best.pt) grown to 3 layers: blocks 0-1
# copied, block 2 new with zero residual outputs (init_blocks -1: the grown model starts as the
# 2-layer function), then 1 epoch on stage 6's data (the corpus, the three DAgger sets and six
# generated corpora, see student_2l_long6.yaml). Measured on seed 7 against stage 5 / 6.
# Seeds 7 (tuning), 11 (test_shipped_model) and 97 (pathformer_bench) are never trained on.
model: {d_model: 128, n_layers: 3, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal}
train: {seed: 14, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 2.0e-4, min_lr: 1.0e-5,
        warmup_steps: 200, weight_decay: 0.01, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 130, threads: 2, init_from: runs/s2l-long5/best.pt, init_blocks: [0, 1, -1],
        extra_corpora: [data/corpus-53755-s3, data/corpus-53755-s4, data/corpus-53755-s5, data/corpus-53755-s6,
                        data/corpus-53755-s8, data/corpus-53755-s9],
        dagger_sets: [data/s2ln-dagger-r1, data/s2l4-dagger-r1, data/s2l5-dagger-r1]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 0.1, length_beta: 1.0}
