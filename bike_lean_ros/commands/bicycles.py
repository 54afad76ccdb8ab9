"""`bike-lean bicycles`: the bicycles and riders known by name, one shown, all ridden."""

import sys


def cmd_bicycles(args):
    """Print the catalogue, or with --show one bicycle as read and as simulated."""
    from bike_lean_ros.model import catalog
    if args.ride is not None:
        from bike_lean_ros.analysis import bicycle_table
        rows, files = bicycle_table.write(args.ride)
        for name in bicycle_table.unheld(rows):
            print(f"bike-lean: the paper's law does not hold the {name} with its rider "
                  '(see the table)', file=sys.stderr)
        print('\n'.join(str(path) for path in files))
        return 0
    if args.show is None:
        if args.rider is not None:
            from bike_lean_ros.model.parameters import ParameterError
            raise ParameterError('--rider: give it with --show NAME')
        lines = catalog.listing()
    else:
        lines = catalog.show(catalog.load_bicycle(args.show, args.rider))
    print('\n'.join(lines))
    return 0
