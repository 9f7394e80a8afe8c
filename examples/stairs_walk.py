"""Talos climbs four 15 cm stairs with the CWC planner and PlaCo tracking."""

from wholebody_cwc.walk import run_walk

if __name__ == "__main__":
    result = run_walk("talos", "stairs", out="out/examples/stairs_walk")
    print(result.summary())
