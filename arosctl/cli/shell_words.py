"""The shell's own words and keys as data: what `help` says, and what the man page of the shell
lists (`docgen`), from one table, so that they cannot drift apart (`tests/test_docs.py` checks).
Teleop's keys are `ui/keys.py`'s table. Pure data: the man page is made without prompt-toolkit.
"""

from __future__ import annotations

SHELL_WORDS = ("connect", "disconnect", "teleop", "view", "get", "help", "exit", "quit", "wait")

# What `help WORD` says of each of the shell's own words (the CLI commands have their --help).
SHELL_WORD_HELP = {
    "connect": "connect [PORT]: talk to the robot on PORT (a serial device, HOST:PORT, sim://MODEL…); with no "
               "PORT, the one the shell started with. The robot connected now is stopped first, and kept if the "
               "new one cannot be reached.",
    "disconnect": "disconnect: stop the robot and close its session; robot commands then fail until 'connect'.",
    "teleop": "teleop [--ros] [--latched]: drive with the keys (arrows, or the ROS layout u i o j k l m , .), "
              "the dashboard above; Space is an emergency stop, letting go of the keys stops (the deadman), "
              "Esc leaves stopped, ? lists the keys. --latched: no deadman.",
    "view": "view all|position|sonar|laser|bumpers|io|flags|config|log|map [5m]: the dashboard's view (the "
            "map with a span, e.g. 'view map 5m'); kept across 'connect'.",
    "get": "get [FIELD…]: fields of the latest SIP (all of them without a name); Tab completes the names.",
    "wait": "wait SECONDS: wait, with the session kept alive; fails (exit 5) if the link is lost meanwhile.",
    "help": "help [COMMAND]: the shell's words and the commands, or one of them in full.",
    "exit": "exit [CODE]: stop the robot, close the session and leave the shell (with CODE, default 0).",
    "quit": "quit: the same as exit.",
}

# The prompt's own keys (prompt-toolkit's line editing aside).
PROMPT_KEYS = ("Tab completes, Ctrl-R searches history, Ctrl-C stops the robot (twice: exit), "
               "Ctrl-Z stops it and suspends (fg: back here), Ctrl-D exits")


def usage_of(word: str) -> str:
    """A word's usage, as its help starts (`connect [PORT]`)."""
    return SHELL_WORD_HELP[word].split(": ", 1)[0]
