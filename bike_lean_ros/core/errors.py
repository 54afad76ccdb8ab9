"""
Exit statuses and the base of every bad-input error, in one place (no imports beyond stdlib).

Bad input (a file, an option, a key) gets one line on stderr naming it and what is wrong,
and EXIT_BAD_INPUT; never a traceback. `quote` bounds how much of a bad value a message
shows, `quote_text` how much of a string.
"""

import reprlib

EXIT_OK = 0
EXIT_FAILURE = 1          # something that is not the user's input went wrong
EXIT_BAD_INPUT = 2        # a file, an option or a key that cannot be used
EXIT_FELL = 3             # bike-lean simulate --fail-on-fall: the bicycle fell
EXIT_STALLED = 4          # bringup --fail-on-stall: the plant's time stood still
EXIT_INTERRUPTED = 130    # SIGINT (Ctrl-C): 128 + 2, as a shell reports it

QUOTE_LIMIT = 200         # characters of a bad value an error message shows at most


class BadInput(ValueError):
    """Input that cannot be used; the message names the file, option or key (exit 2)."""


class Interrupted(Exception):
    """Ctrl-C, caught where something can still be said about it (the message; exit 130)."""


_REPR = reprlib.Repr()
_REPR.maxstring = QUOTE_LIMIT
_REPR.maxother = QUOTE_LIMIT
_REPR.maxlong = 60
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 8
_REPR.maxlevel = 3


def quote(value, limit=QUOTE_LIMIT):
    """
    Return repr(value) cut to at most about `limit` characters, without walking all of it.

    reprlib stops at a few items and levels, so that a YAML alias bomb or a 1 MiB string
    costs nothing to quote.
    """
    try:
        text = _REPR.repr(value)
    except ValueError:    # an int too long for str() (more than 4300 digits)
        text = f'<an integer of {value.bit_length()} bits>'
    return text if len(text) <= limit else text[:limit - 5] + '...' + text[-2:]


def quote_text(text, limit=QUOTE_LIMIT):
    """Return a string cut to at most `limit` characters (with '...' where cut)."""
    text = str(text)
    return text if len(text) <= limit else text[:limit - 3] + '...'


def one_line(text, limit=4 * QUOTE_LIMIT):
    """Return the text on one line: newlines replaced, cut to `limit` characters."""
    return quote_text(' '.join(str(text).split()), limit)
