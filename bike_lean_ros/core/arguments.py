"""
The command line's argument types and output checks: light (argparse and `core` only).

Every bad value is a one-line error naming the option (exit 2, `core/errors.py`); output
files and directories are checked before anything long runs.
"""

import argparse
import math
import os
import re
import sys
import tempfile

from bike_lean_ros.core import errors, limits, names
from bike_lean_ros.core.errors import BadInput, EXIT_BAD_INPUT, quote


class UsageError(BadInput):
    """An option value that cannot be used; reported as 'bike-lean: error: ...', exit 2."""


class Parser(argparse.ArgumentParser):
    """
    argparse with errors on one line (no usage block): 'prog: error: ...', exit 2.

    An unknown option is named even when a required argument is missing too (argparse
    reports only the missing one: `bike-lean --bogus` said "required: COMMAND").
    """

    _given = ()

    def parse_known_args(self, args=None, namespace=None):
        self._given = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def _unknown_options(self):
        """Return the arguments given that look like options this parser does not know."""
        known = self._option_string_actions
        unknown = []
        for text in self._given:
            name = text.split('=', 1)[0]
            if not text.startswith('-') or text == '--' or name in known \
                    or self._negative_number_matcher.match(text):
                continue
            if self.allow_abbrev and name.startswith('--') and any(
                    option.startswith(name) for option in known):
                continue       # an abbreviation argparse takes
            unknown.append(text)
        return unknown

    def error(self, message):
        if message.startswith('the following arguments are required'):
            unknown = self._unknown_options()
            if unknown:
                message = f'unrecognized arguments: {" ".join(unknown)}'
        # Cut any long quoted value argparse echoes (an invalid choice, unknown arguments).
        message = re.sub(r"'([^']{%d,})'" % errors.QUOTE_LIMIT,
                         lambda m: quote(m.group(1)), errors.one_line(message, 10 ** 6))
        message = re.sub(r'[^\s\']{%d,}' % errors.QUOTE_LIMIT,
                         lambda m: errors.quote_text(m.group(0)), message)
        self.exit(EXIT_BAD_INPUT, f'{self.prog}: error: {errors.one_line(message)}\n')


def number(low, high, unit='', low_open=False, what='a number'):
    """Return an argparse type: a finite float in [low, high] ((low, high] with `low_open`)."""
    bracket = '(' if low_open else '['
    bounds = f'{bracket}{low:g}, {high:g}]' + (f' {unit}' if unit else '')

    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected {what}, got {quote(text)}') from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f'expected a finite number in {bounds}, got '
                                             f'{quote(text)}')
        if not ((low < value if low_open else low <= value) and value <= high):
            raise argparse.ArgumentTypeError(f'must be in {bounds}, got {quote(text)}')
        return value
    parse.bounds = bounds
    return parse


CONTROLLER_MODES = names.CONTROLLER_MODES
STEER_MODES = names.STEER_MODES     # their peak_torques add the steer torque
SPEED = number(-limits.MAX_SPEED, limits.MAX_SPEED, 'm/s')
DESIGN_SPEED = number(limits.MIN_DESIGN_SPEED, limits.MAX_SPEED, 'm/s')
DURATION = number(0.0, limits.MAX_DURATION, 's', low_open=True)
STEP = number(limits.MIN_STEP, limits.MAX_STEP, 's')
RATE = number(limits.MIN_RATE, limits.MAX_RATE, 'Hz')
MAX_WORKERS = 64


def whole(low, high):
    """Return an argparse type: a whole number in [low, high]."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected a whole number, got {quote(text)}') \
                from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f'must be in [{low}, {high}], got {value}')
        return value
    parse.bounds = f'[{low}, {high}]'
    return parse


WORKERS = whole(1, MAX_WORKERS)
SUBSCRIBERS = whole(1, 100)
FPS = number(1.0, 60.0, 'Hz')
CONNECT_TIMEOUT = number(0.0, 600.0, 's', low_open=True)
DEFAULT_CONNECT_TIMEOUT = 10.0     # [s] to reach a sweep's --scheduler
WAIT_TIMEOUT = number(0.0, 1e6, 's')   # [s wall] to wait for a graph (0: forever)
NAMESPACE = re.compile(r'^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$')
# The longest name of a graph under a namespace: a fleet's bicycle, then the longest node
# name and its longest parameter service. With it a name stays within ROS's 247 characters
# (RMW_TOPIC_MAX_NAME_LENGTH), which rclpy enforces by raising when the node is made.
LONGEST_NAME_UNDER = '/bike63/path_follower/describe_parameters'
MAX_NAMESPACE = 247 - len('/' + LONGEST_NAME_UNDER)


def namespace_problem(text):
    """Return what is wrong with a ROS namespace ('' for none), or None if nothing is."""
    if not text:
        return None
    if not NAMESPACE.match(text):
        return 'not a valid ROS namespace (letters, digits, _ and /; no token starts with a digit)'
    length = len(text.lstrip('/'))
    if length > MAX_NAMESPACE:
        return (f'{length} characters: a ROS namespace has at most {MAX_NAMESPACE} here '
                "(the graph's names under it must stay within ROS's 247)")
    return None


def namespace(text):
    """Check a ROS namespace for argparse ('' for none) and return it."""
    problem = namespace_problem(text)
    if problem:
        raise argparse.ArgumentTypeError(f'{problem}; got {quote(text)}')
    return text


# -- outputs: checked before anything runs ---------------------------------------------------
def try_writing(directory):
    """
    Make `directory` (and its missing parents) and write a file in it, then undo both.

    Raises OSError if either fails: the only sure test, as the work will do it. os.access
    says yes to root where the writing fails (/proc, /sys, a read-only bind mount seen
    through a writable one) and no where it works (ACLs).
    """
    made, existing = [], os.path.abspath(directory)
    while not os.path.lexists(existing):
        made.append(existing)
        existing = os.path.dirname(existing)
    try:
        for folder in reversed(made):
            os.mkdir(folder)
        descriptor, probe = tempfile.mkstemp(prefix='.bike-lean-write-test-', dir=directory)
        os.close(descriptor)
        os.unlink(probe)
    finally:
        for folder in made:           # the deepest first; one not made was never there
            try:
                os.rmdir(folder)
            except OSError:
                pass


def _cannot(option, path, error):
    return UsageError(f'{option}: {path}: cannot write there: {error.strerror or error}')


def check_output_dir(path, option='--out'):
    """
    Check that the output directory is one or can be made, by trying; BadInput if not.

    Leaves nothing behind: the command makes the directory when it writes into it, after
    its inputs were checked (a missing bag leaves no empty --out behind).
    """
    if os.path.lexists(path) and not os.path.isdir(path):
        raise UsageError(f'{option}: {path} exists and is not a directory')
    existing = os.path.abspath(path)
    while not os.path.lexists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        raise UsageError(f'{option}: cannot create the directory {path}: {existing} is not '
                         'a directory')
    try:
        try_writing(path)
    except OSError as error:
        raise _cannot(option, path, error) from None


def check_output_file(path, force, option='--output'):
    """Refuse an output file that exists (without `force`) or whose directory does not."""
    if os.path.isdir(path):
        raise UsageError(f'{option}: {path} is a directory; give a file name')
    if os.path.lexists(path) and not force:
        raise UsageError(f'{option}: {path} exists already; not overwriting it (add --force '
                         'to replace it)')
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise UsageError(f'{option}: {path}: the directory {os.path.dirname(path) or parent} '
                         'does not exist')
    try:
        try_writing(parent)
    except OSError as error:
        raise _cannot(option, path, error) from None


def check_output_files(directory, file_names, force, option='--out'):
    """Refuse an output directory that holds a file the command writes (without `force`)."""
    taken = [name for name in file_names if os.path.lexists(os.path.join(directory, name))]
    if taken and not force:
        raise UsageError(f'{option}: {os.path.join(directory, taken[0])} exists already; not '
                         'overwriting it (add --force to replace '
                         f'{"it" if len(taken) == 1 else f"the {len(taken)} files"})')


def open_output_file(path, force, option='--output'):
    """Open an output file for text, created exclusively unless `force`."""
    try:
        return open(path, 'w' if force else 'x', encoding='utf-8')
    except FileExistsError:
        raise UsageError(f'{option}: {path} exists already; not overwriting it (add --force '
                         'to replace it)') from None
    except OSError as error:
        raise UsageError(f'{option}: cannot write {path}: {error.strerror or error}') from None
