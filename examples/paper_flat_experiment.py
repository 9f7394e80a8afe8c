"""The paper's flat-ground experiment (Sec. IV-A, Figs. 5-8): CWC vs ZMP, into out/paper-flat."""

from wholebody_cwc.experiments import run_comparison

if __name__ == "__main__":
    summary = run_comparison("paper-flat", "out/paper-flat")
    print(summary["table"])
