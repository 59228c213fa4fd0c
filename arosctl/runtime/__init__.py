"""The threaded runtime: one live robot session over a link (`Robot`), and how to open one."""
