"""Tasks beyond the base :class:`tron1_env.legged_robot.LeggedRobot` (a subclass plus a config each)."""

from tron1_env.tasks.rough import LeggedRobotRough, RoughEnvCfg

__all__ = ["LeggedRobotRough", "RoughEnvCfg"]
