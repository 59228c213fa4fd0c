"""`arosctl serve`: one robot, many programs. serve holds the one session with the robot and
answers any number of clients that speak the robot's own protocol, each as if it had the robot
to itself.

`core` is the rules, sans-IO (clients, the motion holder, each client's watchdog, the handshake
answered locally through `protocol.server_session`): events in, actions out, time passed in.
`hub` is the threads and sockets around it: clients come in through `links.listen` (TCP
listeners and a pty), the robot is a runtime `LiveRobot`.

Layer rule: above `runtime` (it drives a `LiveRobot`) and `links`, below `cli`; never `ui`, `sim` or
`cli`. `core` imports only `protocol` (tests/test_serve_core.py reads its imports).
"""
