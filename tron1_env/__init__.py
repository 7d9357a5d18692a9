"""TRON1 locomotion tasks on MuJoCo Warp, as rsl-rl vectorised environments."""

from tron1_env.config import EnvCfg
from tron1_env.legged_robot import LeggedRobot
from tron1_env.registry import TASKS, load_cfg, make, register

register("tron1_flat", LeggedRobot, EnvCfg, "tron1_flat.yaml")

__all__ = ["EnvCfg", "LeggedRobot", "TASKS", "load_cfg", "make", "register"]
