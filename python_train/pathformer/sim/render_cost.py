"""Render cost of the twin's camera: python -m pathformer.sim.render_cost [--frames N].

Kept apart from color_camera so that the renderer does not import the physics that owns it."""
from __future__ import annotations

import numpy as np

from ..scenes import generate_scene
from .depth_camera import CameraConfig
from .physics import TwinConfig, TwinSim


def _time_main(argv=None) -> int:
    """python -m pathformer.sim.render_cost [--frames N]: render cost (p50 ms) of colour and depth."""
    import argparse
    import time

    ap = argparse.ArgumentParser(prog="python -m pathformer.sim.render_cost", description=_time_main.__doc__)
    ap.add_argument("--frames", type=int, default=20)
    args = ap.parse_args(argv)
    for w, h in ((320, 240), (640, 480)):
        sim = TwinSim(generate_scene(np.random.default_rng(3), density="medium"),
                      TwinConfig(camera=CameraConfig(width=w, height=h)))
        sim.render_color()  # GL context set-up is not part of a frame

        def p50(f):
            out = []
            for _ in range(args.frames):
                t0 = time.perf_counter()
                f()
                out.append(1e3 * (time.perf_counter() - t0))
            return round(float(np.median(out)), 1)

        print(f"{w}x{h}: colour {p50(sim.render_color)} ms, depth {p50(sim.render_depth)} ms "
              f"(p50 of {args.frames}, medium scene)")
        sim.close_renderers()
    return 0


if __name__ == "__main__":
    import sys
    sys.exit(_time_main())
