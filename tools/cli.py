"""The `fwmav` command line."""
import argparse
import sys

from .build import build_fmus


def main(argv=None):
    parser = argparse.ArgumentParser(prog="fwmav", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="show tracebacks")
    commands = parser.add_subparsers(dest="command", required=True)
    build = commands.add_parser("build", help="build the four FMUs")
    build.add_argument("--out", default="build", help="output folder (default build/)")
    args = parser.parse_args(argv)
    try:
        if args.command == "build":
            for name, path in build_fmus(args.out).items():
                print(f"{name}: {path}")
        return 0
    except Exception as error:
        if args.debug:
            raise
        print(f"fwmav: error: {error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
