"""`pathformer trials`: the paper's D2 (reach and pick by workspace range) and D3 (language
pick-and-place in clutter with injected events) run against the deployed stack, the MuJoCo twin
and pathformer_rt over real LCM in a private network namespace, and judged on the twin's ground
truth (docs/trials.md).

  plan.py      the trials of a suite: scenes, targets, instructions, injections (a pure function of the seed)
  phrasing.py  instructions as people write them, in the held-out style of tests/data/phrasings.tsv
  judge.py     success and failure mode of one trial from the twin's monitor summary and the daemon's status
  runner.py    the worker inside the namespace: one fresh twin + daemon per trial, records appended (resumable)
  report.py    summary.json, summary.md, d2.png / d3.png from the records
  cli.py       the `pathformer trials` subcommand
"""
