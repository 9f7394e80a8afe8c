"""API use in a research script: a schedule by hand, plan, evaluate the contact forces, track."""

import numpy as np

from wholebody_cwc import (
    BoundaryConditions,
    ContactSchedule,
    ContactSurface,
    CwcPlanner,
    CwcWeights,
    Footstep,
    GaitTiming,
    Humanoid,
)
from wholebody_cwc.geometry.spatial import rotation_about_axis
from wholebody_cwc.planning.evaluation import evaluate_plan
from wholebody_cwc.wholebody.tracker import track_plan


def main() -> None:
    robot = Humanoid.from_name("talos")
    q0 = robot.q_nominal
    mu = 0.7
    left, right = robot.sole_contact(q0, "left", mu), robot.sole_contact(q0, "right", mu)
    # left foot onto a 4 cm block tilted 10 degrees about x, right foot beside it on the ground
    block = ContactSurface("block", left.position + [0.25, 0.0, 0.04],
                           rotation_about_axis([1, 0, 0], np.radians(10)), left.vertices, mu)
    beside = ContactSurface("right_2", right.position + [0.25, 0.0, 0.0], right.rotation,
                            right.vertices, mu)
    schedule = ContactSchedule.from_footsteps(
        left, right, [Footstep("left", block), Footstep("right", beside)],
        GaitTiming(initial_double_support=0.8, single_support=0.8, double_support=0.4,
                   final_double_support=0.8))
    planner = CwcPlanner(schedule, robot.mass, robot.name,
                         nominal_com_height=robot.nominal_com_height)
    plan = planner.plan(BoundaryConditions(initial_com=robot.nominal_com),
                        weights=CwcWeights(margin=1.0, momentum=2.0, com_acceleration=1.0))
    print(plan.summary())

    evaluation = evaluate_plan(plan)           # per-contact forces in the Coulomb cones
    print(evaluation.summary())

    motion = track_plan(robot, plan)            # PlaCo IK, hard CoM and stance soles
    print(motion.consistency_report(robot, plan).summary())
    plan.save("out/examples/research/plan.json")
    motion.save_npz("out/examples/research/motion.npz")


if __name__ == "__main__":
    main()
