"""config/lcm_channels.yaml as its two readers see it: the C++ loader (pathformer_rt --dump-config)
and the Python one (pathformer.sim.config) give the same channel names and LCM types, every type is
a struct of proto_lcm/, and a file naming a type the codecs do not carry is refused by both.

  python tests/cli/channel_types_agree.py <pathformer_rt>       (ctest -R channel_types_agree)
"""
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from pathformer.sim.config import DEFAULT_CONFIG_PATH, load_config
from pathformer.sim.lcm_types import PROTO_DIR


def cpp_channels(rt: str, path: Path) -> dict:
    out = subprocess.run([rt, "--channels", str(path), "--dump-config"], capture_output=True, text=True, timeout=60)
    if out.returncode != 0:
        raise SystemExit(f"pathformer_rt --channels {path} --dump-config: exit {out.returncode}: {out.stderr}")
    return {k: (v["name"], v["type"]) for k, v in yaml.safe_load(out.stdout)["bus"]["channels"].items()}


def main() -> int:
    rt = sys.argv[1]
    fails = []
    with tempfile.TemporaryDirectory() as d:
        override = Path(d) / "override.yaml"      # the short form keeps the type; a renamed channel
        override.write_text("channels:\n  plan: MY_PLAN\n  status: {name: MY_STATUS, type: status_t}\n")
        for path in (DEFAULT_CONFIG_PATH, override):
            py = load_config(path).channel_types()
            cpp = cpp_channels(rt, path)
            if py != cpp:
                fails.append(f"{path}: the readers differ:\n  python {py}\n  c++    {cpp}")
            for key, (_name, t) in py.items():
                f = PROTO_DIR / f"{t}.lcm"
                if not f.is_file() or f"struct {t}" not in f.read_text():
                    fails.append(f"{path}: channel {key}: no struct {t} in {f}")
        if load_config(override).channels.plan != "MY_PLAN" or load_config(override).types.plan != "plan_t":
            fails.append("override: the short form did not keep the type")
        wrong = Path(d) / "wrong.yaml"             # an existing type, but not the one carried on the channel
        wrong.write_text("channels:\n  plan: {name: PATHFORMER_PLAN, type: status_t}\n")
        out = subprocess.run([rt, "--channels", str(wrong), "--dump-config"], capture_output=True, text=True, timeout=60)
        if out.returncode != 2 or "channels.plan.type" not in out.stderr:
            fails.append(f"c++ accepted a wrong type (exit {out.returncode}): {out.stderr}")
        try:
            load_config(wrong)
            fails.append("python accepted a wrong type")
        except ValueError as e:
            if "channels.plan.type" not in str(e):
                fails.append(f"python refused the wrong type for another reason: {e}")
    for f in fails:
        print("FAIL", f)
    print(f"channel_types_agree: {'ok' if not fails else f'{len(fails)} failures'}: "
          f"{len(load_config(DEFAULT_CONFIG_PATH).channel_types())} channels")
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
