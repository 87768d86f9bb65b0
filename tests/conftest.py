"""Test-suite settings: headless MuJoCo rendering (set before anything imports mujoco)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
