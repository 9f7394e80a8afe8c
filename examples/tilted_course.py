"""The tilted cinder-block course (mu = 0.4): CWC and ZMP plans side by side, each tracked."""

import numpy as np

from wholebody_cwc.walk import run_walk

if __name__ == "__main__":
    for planner in ("cwc", "zmp"):
        result = run_walk("talos", "tilted", planner=planner,
                          out=f"out/examples/tilted_course_{planner}")
        evaluation = result.evaluation
        print(result.summary())
        print(f"  {planner}: {np.count_nonzero(result.plan.margin < 0)} knots with a negative "
              f"margin, {np.count_nonzero(evaluation.friction_violation)} friction violations\n")
