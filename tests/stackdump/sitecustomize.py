"""Loaded by the programs the pty tests start (through PYTHONPATH): SIGUSR1 writes every thread's
Python stack to the file named in AROSCTL_TEST_STACKS, so that a test whose program stops responding
can say where it stands."""

import faulthandler
import os
import signal

_path = os.environ.get("AROSCTL_TEST_STACKS")
if _path:
    _file = open(_path, "w")  # noqa: SIM115 - open for the program's life: faulthandler writes to its descriptor
    faulthandler.register(signal.SIGUSR1, file=_file, all_threads=True)
