# The teacher's value head: dagger_r2.yaml's trunk and policy head frozen (its logits stay
# bit-identical), a fresh 2-layer head estimating the steps to the current sub-goal (what a step
# token's inputs determine; the decoders add the later legs' L1 lengths), trained on the corpus plus
# three DAgger rounds' expert-labelled states (the third: `pathformer dagger ... --seed 2` with
# dagger_r2.yaml's model), with L_len's smooth-L1 transition at 1 step (the default 64-step
# transition leaves the few-step errors that rank beam rivals unpenalised). This is the teacher the
# student starts from (`pathformer import-onnx` of its export).
model: {d_model: 128, n_layers: 4, n_heads: 4, d_ff: 512, t_max: 256, scene_tokens: true, value_hidden: 256,
        value_target: subgoal}
train: {seed: 0, epochs: 1, batch_packs: 6, max_pack_tokens: 512, lr: 1.0e-3, min_lr: 1.0e-5,
        warmup_steps: 100, weight_decay: 0.0, grad_clip: 1.0, eval_every: 200, val_packs: 96,
        max_minutes: 0, threads: 2, init_from: runs/dagger-r2/checkpoint.pt,
        dagger_sets: [data/dagger-r1, data/dagger-r2, data/dagger-r3], train_only: [len_head]}
loss: {coord: 0.5, valid: 0.1, cov: 0.1, length: 1.0, length_beta: 1.0}
