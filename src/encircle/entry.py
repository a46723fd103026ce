"""The ``encircle`` executable: signals are routed first, so that even a Ctrl-C or a SIGTERM
while the libraries load ends with one line and 128 + the signal, never a traceback."""

from __future__ import annotations

import sys


def main() -> None:
    from encircle import signals

    signals.install()
    try:
        from encircle.cli import main as cli_main

        code = cli_main()
    except KeyboardInterrupt as exc:
        sys.stderr.write(f"interrupted ({signals.name(exc)}) while starting\n")
        code = signals.exit_code(exc)
    signals.ignore_from_now()
    sys.exit(code)


if __name__ == "__main__":
    main()
