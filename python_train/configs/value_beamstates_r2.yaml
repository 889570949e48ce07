# Value head, second round (session 28; models/MODEL_CARD.md step 19): stage 11's head (runs/vbs,
# step 18) fine-tuned again, trunk and policy frozen, on the corpus, the first round's beam states
# (stage 10's beam, seed 30) and the states stage 11's own beam ranks on 6,000 other train requests
# (`pathformer dagger --model models/pathformer.onnx --decoder beam --seed 32`). A better head moves
# the beam to states the first round never labelled; this round labels them.
model: {d_model: 128, n_layers: 2, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: false, value_hidden: 256,
        value_target: subgoal, value_turn_cost: 5.0, coarse_patch: [3, 3, 2], coarse_block: 3}
train: {seed: 33, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 2.0e-4, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 1000, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/vbs/checkpoint.pt, train_only: [len_head],
        dagger_sets: [data/beamstates-s0, data/beamstates-s0-r2]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
