"""TRON1 locomotion tasks on MuJoCo Warp, as rsl-rl vectorised environments."""

from tron1_env.config import EnvCfg
from tron1_env.legged_robot import LeggedRobot
from tron1_env.registry import TASKS, load_cfg, make, register
from tron1_env.tasks import LeggedRobotRough, RoughEnvCfg

register("tron1_flat", LeggedRobot, EnvCfg, "tron1_flat.yaml")
register("tron1_rough", LeggedRobotRough, RoughEnvCfg, "tron1_rough.yaml")

__all__ = ["EnvCfg", "LeggedRobot", "LeggedRobotRough", "RoughEnvCfg", "TASKS", "load_cfg", "make", "register"]
