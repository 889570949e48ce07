# Turn-aware value head: student_2l_coarse.yaml's trunk and policy head frozen (its logits stay
# bit-identical), a fresh "subgoal" head whose target adds value_turn_cost steps per change of
# direction on the expert's rest of the leg: the expert's tie-break after length is the fewest turns,
# which a steps-only head cannot rank. 5 = tau / w of the beam's weights at the time (0.5 nats per
# turn taken, 0.1 per step to go), so turns taken and turns to go cost the same. Corpus train split
# only (DAgger records without turn counts are left out of this target).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 22, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-3, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 500, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/s7c/checkpoint.pt, train_only: [len_head]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
