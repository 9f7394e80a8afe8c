"""The paper's tilted-terrain experiment (Sec. IV-B, Figs. 9-12): CWC vs ZMP, out/paper-tilted."""

from wholebody_cwc.experiments import run_comparison

if __name__ == "__main__":
    summary = run_comparison("paper-tilted", "out/paper-tilted")
    print(summary["table"])
