"""Talos walks 6 steps on flat ground: CWC plan, PlaCo tracking, offline Meshcat animation."""

from wholebody_cwc.walk import run_walk

if __name__ == "__main__":
    result = run_walk("talos", "flat", steps=6, out="out/examples/flat_walk")
    print(result.summary())
    print("open out/examples/flat_walk/walk.html in a browser (works offline)")
