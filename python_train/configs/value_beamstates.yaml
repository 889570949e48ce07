# The shipped weights: the value head on the beam's own states. value_turns_joint4.yaml's trunk and
# policy head frozen (its logits stay bit-identical), its "subgoal" head fine-tuned on the corpus and
# on every state the exported beam ranked on 6,000 train requests (`pathformer dagger --decoder beam`),
# each labelled with the expert's steps and turns to its sub-goal. The beam's key compares the head's
# estimates of rival hypotheses, most of them off the expert's path, where the head had seen no
# target: with the expert's exact cost in its place the beam gets 0.9783 stepwise on 300 seed-7
# requests at w = 0.1, 0.9924 at w = 0.3 (the head: 0.9697).
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 30, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 3.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/s10/checkpoint.pt, train_only: [len_head],
        dagger_sets: [data/beamstates-s0]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
