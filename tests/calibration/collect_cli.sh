#!/bin/sh
# pathformer_calibrate collect's input edge, without a daemon (in-process LCM, memq://): usage
# errors exit 2; a missing or malformed poses file, a daemon that does not answer and a bus without
# joint states are clear errors (exit 1) and nothing crashes.
# The command key lives in the test's own key dir (no dependence on the user's cache or on which
# test ran first); one run without it checks the missing-key error.
# usage: collect_cli.sh PATHFORMER_CALIBRATE WORK_DIR PATHFORMER_KEYS
set -u
CAL=$1; WORK=$2; KEYS=$3
rm -rf "$WORK"; mkdir -p "$WORK"
fail() { echo "FAIL: $*"; exit 1; }
PATHFORMER_KEYS="$WORK/keys"; export PATHFORMER_KEYS
K="--camera-serial cam1 --width 640 --height 480 --fx 600 --fy 600 --cx 319.5 --cy 239.5 --lcm-url memq://"
expect() {  # expect RC PATTERN -- command...
  want_rc=$1; pattern=$2; shift 3
  "$@" > "$WORK/out" 2> "$WORK/err" < "${IN:-/dev/null}"
  rc=$?
  [ "$rc" -eq "$want_rc" ] || fail "exit $rc (want $want_rc) for: $* ($(cat "$WORK/err"))"
  grep -q -- "$pattern" "$WORK/err" || fail "no '$pattern' in stderr of: $* ($(cat "$WORK/err"))"
}
expect 2 "give --poses FILE or --manual N" -- "$CAL" collect --out "$WORK/a" --capture-cmd true $K
expect 2 "are required" -- "$CAL" collect --poses p.yaml --out "$WORK/a" --width 640
expect 2 "fx and fy" -- "$CAL" collect --poses p.yaml --out "$WORK/a" --capture-cmd true --camera-serial c --width 640 --height 480
expect 1 "cannot open poses file" -- "$CAL" collect --poses "$WORK/nope.yaml" --out "$WORK/a" --capture-cmd true $K
printf 'targets_mm: [[200, 0, .nan]]\n' > "$WORK/nan.yaml"
expect 1 "targets_mm\[0\]\[2\] is not a finite number" -- "$CAL" collect --poses "$WORK/nan.yaml" --out "$WORK/a" --capture-cmd true $K
printf 'targets_mm: [[200, 0]]\n' > "$WORK/short.yaml"
expect 1 "must be \[x, y, z\]" -- "$CAL" collect --poses "$WORK/short.yaml" --out "$WORK/a" --capture-cmd true $K
printf 'targets_mm: [[200, 0, 150, 10]]\n' > "$WORK/four.yaml"
expect 1 "or \[x, y, z, tilt_x_deg, tilt_y_deg\]" -- "$CAL" collect --poses "$WORK/four.yaml" --out "$WORK/a" --capture-cmd true $K
printf 'targets_mm: [[200, 0, 150], [200, 0, 150, 50, 0]]\n' > "$WORK/steep.yaml"
expect 1 "targets_mm\[1\]: a tilt is at most 45 deg" -- "$CAL" collect --poses "$WORK/steep.yaml" --out "$WORK/a" --capture-cmd true $K
printf 'targets_mm: [[200, 0, 150]]\n' > "$WORK/one.yaml"
expect 1 "key file .*cmd.key is missing" -- "$CAL" collect --poses "$WORK/one.yaml" --out "$WORK/a" --capture-cmd true \
    --timeout-s 1 $K
"$KEYS" ensure cmd > /dev/null || fail "pathformer_keys ensure cmd failed"
expect 1 "no answer from the daemon" -- "$CAL" collect --poses "$WORK/one.yaml" --out "$WORK/a" --capture-cmd true \
    --timeout-s 1 $K
printf '\n' > "$WORK/enter"
IN="$WORK/enter" expect 1 "no joint state on the bus" -- "$CAL" collect --manual 1 --out "$WORK/b" --capture-cmd true --settle-s 0.1 $K
[ -f "$WORK/b/views.yaml" ] || fail "collect --manual wrote no views file"
echo "collect cli: ok"
