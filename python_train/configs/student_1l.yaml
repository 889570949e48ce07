# One-block student of stage 10 (session 26; models/MODEL_CARD.md): stage 10's embeddings,
# occupancy features, heads and block 0 (init_blocks [0]: teacher-forced val accuracy at step 0
# 0.9699 against 0.9187 from block 1, 48 D1 val packs), then one epoch on the corpus and the seed-1
# and seed-2 corpora, as stage 10's epoch. Asks whether a policy call half as deep keeps the beam's
# accuracy (issue #4's greedy latency is the per-token cost of the blocks and the features).
model: {d_model: 128, n_layers: 1, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 26, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 3.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/s10/checkpoint.pt, init_blocks: [0],
        extra_corpora: [data/corpus-53755-s1, data/corpus-53755-s2]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
