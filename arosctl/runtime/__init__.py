"""The threaded runtime: one live robot session over a link (`LiveRobot`), and how to open one.

Layer rule: imports `protocol`, `links`, `io`, `maps`, `route` and `arosctl.errors`; never `ui` or `cli`. It
stands above both `links` and the simulator and joins them: `connect` puts the simulator's sim://
handler on pyserial's search path by name (the simulator loads only when a sim:// port opens).
Owns the I/O thread, keep-alive timing, listeners, signals during the safe close
(`signals`), the one way to open a --port with `--baud auto` (`connect.open_port`), the config
file's profiles (`profiles`), live traffic for sniff (`traffic`), motions (`motion`: one at a
time, timed by the `LiveRobot`'s clock; with `reached`: a goal already reached; `goto` for
`drive --to`, along a route `arosctl.route` plans), the one check of whether the robot may move
(`readiness`), a held velocity set-point (`held_velocity`) and the sonar ring gathered over the
cycle (`sonar_ring`), the last two for the Python API, and where the odometry frame lies on a map
(`placement`: the map known for a session, from `--map`, the shell or the simulator). The
protocol state it reads belongs to `ClientSession`; it reports a failed link in, never sets it.
"""
