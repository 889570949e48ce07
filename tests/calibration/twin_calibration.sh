#!/bin/sh
# The twin test of the calibration: render a ChArUco board in MuJoCo in both set-ups (eye-to-hand:
# the twin's fixed camera, board on the flange; eye-in-hand: camera on the flange, board on the
# table), solve with pathformer_calibrate, and require the twin's camera pose within 2 mm / 0.2 deg.
# Then the tilted pose sets of collect (tests/data/calib_poses_*.yaml) in both set-ups. Also: a set cut
# to 9 views is refused, and the refusal writes no file.
# usage: twin_calibration.sh PATHFORMER_CALIBRATE PYTHON SOURCE_DIR WORK_DIR [VIEWS]
set -eu
CAL=$1; PY=$2; SRC=$3; WORK=$4; VIEWS=${5:-15}
export MUJOCO_GL="${MUJOCO_GL:-egl}"
export PYTHONPATH="$SRC/python_train${PYTHONPATH:+:$PYTHONPATH}"
rm -rf "$WORK"; mkdir -p "$WORK"
"$CAL" board --out "$WORK/board.png" --px-per-square 200 --margin-px 100
for setup in eye_to_hand eye_in_hand; do
  "$PY" -m pathformer.sim.calib_render render --board "$WORK/board.png" --setup "$setup" --views "$VIEWS" \
      --seed 0 --out "$WORK/$setup"
  "$CAL" solve --views "$WORK/$setup/views.yaml" --out "$WORK/$setup/extrinsics.yaml" > "$WORK/$setup/solve.json"
  cat "$WORK/$setup/solve.json"
  "$PY" -m pathformer.sim.calib_render compare --truth "$WORK/$setup/truth.yaml" \
      --extrinsics "$WORK/$setup/extrinsics.yaml" --max-translation-mm 2 --max-rotation-deg 0.2
done
# The tilted pose sets that collect drives through the daemon's tilted reach (tests/data, made by
# pathformer.sim.calib_poses; partial boards allowed as there): the same tolerance.
for setup in eye_in_hand eye_to_hand; do
  facing=tool; [ "$setup" = eye_to_hand ] && facing=back
  "$PY" -m pathformer.sim.calib_render render --board "$WORK/board.png" --setup "$setup" --board-facing "$facing" \
      --poses "$SRC/tests/data/calib_poses_$setup.yaml" --image-margin-px -120 --seed 0 --out "$WORK/tilted_$setup"
  "$CAL" solve --views "$WORK/tilted_$setup/views.yaml" --out "$WORK/tilted_$setup/extrinsics.yaml" \
      > "$WORK/tilted_$setup/solve.json"
  cat "$WORK/tilted_$setup/solve.json"
  "$PY" -m pathformer.sim.calib_render compare --truth "$WORK/tilted_$setup/truth.yaml" \
      --extrinsics "$WORK/tilted_$setup/extrinsics.yaml" --max-translation-mm 2 --max-rotation-deg 0.2
done
# Too few views: refused with the reason, exit status 1, no extrinsics file.
"$PY" - "$WORK/eye_to_hand/views.yaml" "$WORK/eye_to_hand/views9.yaml" <<'PYEOF'
import sys, yaml
d = yaml.safe_load(open(sys.argv[1]))
d["views"] = d["views"][:9]
yaml.safe_dump(d, open(sys.argv[2], "w"), sort_keys=False)
PYEOF
set +e
"$CAL" solve --views "$WORK/eye_to_hand/views9.yaml" --out "$WORK/eye_to_hand/refused.yaml" 2> "$WORK/refused.err" >/dev/null
rc=$?
set -e
cat "$WORK/refused.err"
[ "$rc" -eq 1 ] || { echo "FAIL: 9 views: exit $rc, expected 1"; exit 1; }
grep -q "too few views: 9" "$WORK/refused.err" || { echo "FAIL: no 'too few views' reason"; exit 1; }
[ ! -e "$WORK/eye_to_hand/refused.yaml" ] || { echo "FAIL: a refused solve wrote a file"; exit 1; }
echo "twin calibration: ok"
