"""The exit codes of every ``sss-canonical`` subcommand, and the epilog of their ``--help``.

0 success; 1 bad input (a corrupt or truncated file, an unknown topic, a refused parameter, an
output that cannot be written, or an incomplete read: the input holds fewer messages or bytes
than it declares; a one-line reason on stderr, partial output kept valid); 2 bad command line
(argparse's usage error); 130, 143, 129 stopped by SIGINT (Ctrl-C), SIGTERM, SIGHUP: 128 + the
signal number, outputs closed and valid. (No import of the library here: the entry point's
``--help`` loads nothing else.)
"""

from __future__ import annotations

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_CODES_HELP",
    "EXIT_HANGUP",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_TERMINATED",
    "EXIT_USAGE",
]

EXIT_OK = 0
EXIT_BAD_INPUT = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT
EXIT_TERMINATED = 143  # 128 + SIGTERM
EXIT_HANGUP = 129  # 128 + SIGHUP
#: The epilog of every subcommand's --help.
EXIT_CODES_HELP = (
    "Exit codes: 0 ok; 1 bad input, an output that cannot be written, or an incomplete read "
    "(fewer messages or bytes than the input declares): a one-line reason on stderr, partial "
    "output kept valid; 2 bad command line; 130 / 143 / 129 stopped by SIGINT / SIGTERM / "
    "SIGHUP (outputs closed and valid)."
)
