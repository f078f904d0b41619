"""The Local Planner (LP): a goal-masked diffusion policy that turns the recent camera frames, a subgoal image and
the subgoal's offset from the robot into candidate trajectories, with a temporal-distance head for localisation."""

from pathlib import Path


def default_weights() -> Path:
    """Folder of the shipped checkpoint."""
    from kiterunner.outputs import shipped_weights

    return shipped_weights("local_planner")
