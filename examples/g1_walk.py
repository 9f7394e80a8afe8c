"""Unitree G1 walks on flat ground (sole frames added from its collision spheres)."""

from wholebody_cwc.walk import run_walk

if __name__ == "__main__":
    result = run_walk("g1", "flat", steps=6, out="out/examples/g1_walk")
    print(result.summary())
