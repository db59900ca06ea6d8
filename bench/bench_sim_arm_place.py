"""Pick-and-place with the Panda arm (IK by mink) against the floating hand on the same planned moves:
each object of synthetic scenes (`bopask synth`, seed 3) carried along the planned path onto the next
one, both ways side by side: successes, moves the arm could not follow (IK), neighbours knocked over,
goal misses, and time per move."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

SCENES, OBJECTS = 6, 6


def main() -> None:
    from bopask.sim.panda import panda_urdf

    if panda_urdf() is None:
        print("skipped: the Panda model needs the `pybullet` package")
        return
    from tests.helpers_sim import layout_place_outcomes

    from bopask.sim.config import SimConfig
    from bopask.sim.evaluate import dataset_layouts
    from bopask.synth import SynthConfig, synth

    res = {"none": [], "mink": []}
    secs = dict.fromkeys(res, 0.0)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "synth"
        synth(SynthConfig(out=root, scenes=SCENES, frames=1, objects=OBJECTS, seed=3))
        for layout in dataset_layouts(root, "test"):
            for arm in res:
                t = time.perf_counter()
                res[arm] += [o for o in layout_place_outcomes(layout, SimConfig(arm=arm)) if o.planned]
                secs[arm] += time.perf_counter() - t
    n = len(res["none"])
    print(f"{n} planned pick-and-place moves ({SCENES} synthetic scenes)")
    for arm, name in (("none", "floating hand"), ("mink", "arm (mink)")):
        os_ = res[arm]
        ok = sum(o.success for o in os_)
        print(f"{name}: success {ok}/{n} = {ok / max(n, 1):.1%}; unreachable {sum(not o.reachable for o in os_)}, "
              f"knocked a neighbour {sum(bool(o.knocked) for o in os_)}, "
              f"missed the goal {sum(o.error_m > SimConfig().place_tolerance_m for o in os_)}; "
              f"{secs[arm] / max(n, 1) * 1000:.0f} ms per move")
    both = sum(a.success and b.success for a, b in zip(res["none"], res["mink"], strict=True))
    print(f"both succeed on {both}/{n}; arm / hand success ratio "
          f"{sum(o.success for o in res['mink']) / max(sum(o.success for o in res['none']), 1):.2f}")


if __name__ == "__main__":
    main()
