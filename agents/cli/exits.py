"""The exit codes of every ``dsbp`` command."""

EXIT_FAILED = 1  # the command ran but its result is a failure (no plan, a failed episode)
EXIT_BAD_INPUT = 2  # bad arguments or input files (the message names the thing)
EXIT_OS_ERROR = 74  # the OS could not read or write a file (EX_IOERR of sysexits.h)
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT)
EXIT_CODES = """exit codes:
  0    success
  1    the command ran but failed (no plan found, an episode failed, an invalid scenario file)
  2    bad input: an argument, option value or input file (the one-line message names it),
       or a missing optional extra (the message says which to install)
  74   an operating-system error reading or writing a file (permission denied, disk full,
       file size limit, name too long, not a directory, ...)
  130  interrupted (Ctrl-C)"""
