"""The one place for the exit statuses of every command and node of the package."""

EXIT_OK = 0
EXIT_CHILD_DIED = 1      # bringup: a node of the graph exited; a node gave up (start timeout)
EXIT_BAD_INPUT = 2       # a bad option, file, key or parameter: one line on stderr
EXIT_FELL = 3            # with --fail-on-fall: the bicycle fell
EXIT_INTERRUPTED = 130   # Ctrl-C (128 + SIGINT) where the work was cut short
