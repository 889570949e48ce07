#!/bin/sh
# pathformer_eval's command line: bad flags are refused with a readable message and exit status 2
# (nothing written), and the beam options reach the decoder (recorded in metrics.json).
# usage: pathformer_eval_args.sh PATHFORMER_EVAL PYTHON SOURCE_DIR
set -u
EVAL=$1 PY=$2 SRC=$3
TMP=$(mktemp -d /tmp/pathformer_eval_args_XXXXXX)
trap 'rm -rf "$TMP"' EXIT
fail=0
refuse() {  # expected message, then the arguments
  msg=$1; shift
  out=$("$EVAL" "$@" 2>&1); rc=$?
  if [ "$rc" -ne 2 ] || ! printf '%s' "$out" | grep -qF -- "$msg"; then
    echo "FAIL: $* -> rc $rc, output: $out (expected rc 2 and '$msg')"; fail=1
  fi
}
base="--corpus $TMP/none --split all --decoder beam --out $TMP/o"
for bad in -1 nan inf 1e999 0.1x ""; do
  refuse "--value-weight must be a finite number >= 0" $base --value-weight "$bad"
  refuse "--turn-penalty must be a finite number >= 0" $base --turn-penalty "$bad"
  refuse "--beam-prune must be a finite number >= 0" $base --beam-prune "$bad"
done
refuse "--leg-best must be true or false" $base --leg-best yes
refuse "--rollout-draft must be an integer in [0, 64]" $base --rollout-draft 65
refuse "--rollout-rows must be an integer in [1, 64]" $base --rollout-rows 0
refuse "--value-weight given twice" $base --value-weight 0.1 --value-weight 0.2
refuse "--turn-penalty needs a value" $base --turn-penalty
refuse "unknown argument '--dominance'" $base --dominance true
[ -e "$TMP/o" ] && { echo "FAIL: a refused command wrote $TMP/o"; fail=1; }

# The options in effect: a 6-trajectory corpus, the embedded model's beam with each option set.
(cd "$SRC/python_train" && "$PY" -m pathformer.cli corpus --n 6 --seed 5 --quiet --out "$TMP/c") > "$TMP/c.log" 2>&1 \
  || { echo "FAIL: corpus generation, see:"; cat "$TMP/c.log"; exit 1; }
"$EVAL" --corpus "$TMP/c" --split all --decoder beam --value-weight 0.25 --turn-penalty 0.75 \
  --leg-best false --beam-prune 3.5 --rollout-draft 8 --out "$TMP/e" > "$TMP/e.log" 2>&1 || { echo "FAIL: eval, see:"; cat "$TMP/e.log"; exit 1; }
"$PY" - "$TMP/e/metrics.json" <<'PYEOF' || fail=1
import json, sys
d = json.load(open(sys.argv[1]))["decode_config"]
want = {"value_weight": 0.25, "turn_penalty": 0.75, "leg_best": False, "merge": True, "prune": 3.5,
        "rollout_draft": 8}
bad = {k: d.get(k) for k, v in want.items() if d.get(k) != v}
if bad:
    print("FAIL: decode_config", bad, "expected", want)
    sys.exit(1)
PYEOF
[ "$fail" -eq 0 ] && echo "pathformer_eval arguments: ok"
exit "$fail"
