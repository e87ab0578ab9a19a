"""The `fwmav` console script. The command line's modules take a fraction of a second to load; a Ctrl-C
then ends the command as one later does (exit code 130, one line), not with a traceback."""

import sys


def main() -> int:
    try:
        from fwmav.tools.cli import main as command
    except KeyboardInterrupt:
        print("fwmav: interrupted (Ctrl-C) while starting: nothing was done", file=sys.stderr)
        return 130
    return command()
