# Turn-aware value, trunk included: value_turns.yaml's model with everything trained, 1 epoch on the
# corpus at lr 1e-4, so the trunk can carry what the head needs (val L_len 0.0123 -> 0.0081; the head
# alone for 3 epochs: 0.0109).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 22, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 0, threads: 1, init_from: runs/vturn5/checkpoint.pt}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
