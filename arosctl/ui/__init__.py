"""Rendering for terminals: the rich dashboard, teleop keys, live tables.

Imports `runtime`, `protocol` and `render` only, never `cli` (the shell, a front end, lives in
`cli/shell.py` and uses these pieces).
"""
