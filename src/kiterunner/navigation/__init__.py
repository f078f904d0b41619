"""Navigation: the policy interface every method implements, the registry of methods, the instruction -> route
seam, route following, and KiteRunner with its ablations. Nothing here imports the simulator."""

from kiterunner.navigation.policy import Action, NavigationPolicy, NavigationTask, Observation
from kiterunner.navigation.registry import make_policy, policy_names

__all__ = ["Action", "NavigationPolicy", "NavigationTask", "Observation", "make_policy", "policy_names"]
