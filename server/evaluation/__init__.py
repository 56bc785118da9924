"""Evaluation: closed-loop rollouts on the simulator through the client–server path a robot uses."""
