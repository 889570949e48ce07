# The turn-aware model, more data: value_turns_joint1.yaml's run trained one epoch on the corpus and
# the generated corpora of seeds 1 and 2. Its policy is the shipped model's policy, bit for bit.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 25, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 1, init_from: runs/vturn5-joint/checkpoint.pt,
        extra_corpora: [data/corpus-53755-s1, data/corpus-53755-s2]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
