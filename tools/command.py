"""The `fwmav` console script. The command line's modules take a fraction of a second to load; a Ctrl-C
then ends the command as one later does (exit code 130, one line), not with a traceback. Loading
registers the parts, robots and scenarios, ours and the plugins': a declaration refused then (a
name used twice, a unit that is not one, a plugin that does not load) is one line too, exit code 1
(with --debug, the traceback)."""

import sys


def main() -> int:
    try:
        from fwmav.tools.cli import main as command
    except KeyboardInterrupt:
        print("fwmav: interrupted (Ctrl-C) while starting: nothing was done", file=sys.stderr)
        return 130
    except (ValueError, ImportError) as error:
        if "--debug" in sys.argv:
            raise
        print(f"fwmav: error: {error}", file=sys.stderr)
        return 1
    return command()
