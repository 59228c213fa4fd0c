"""Rendering for terminals: the rich dashboard, teleop keys, live tables.

Layer rule: imports `runtime`, `protocol`, `maps` and `render`, never `cli` (the shell, a front
end, lives in `cli/shell.py` and uses these pieces). Owns what is drawn, not what is done; the
teleop keys are a table (`keys`) that `?` and the shell's man page are both made from, and the
robot's state words on every header are `robot_state`'s.
"""
