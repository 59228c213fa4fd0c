"""Rendering for terminals: the rich dashboard, teleop keys, live tables.

Layer rule: imports `runtime`, `protocol`, `maps` and `render`, never `cli` (the shell, a front
end, lives in `cli/shell.py` and uses these pieces). Owns what is drawn, not what is done.
"""
