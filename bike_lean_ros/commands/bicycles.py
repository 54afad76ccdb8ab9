"""`bike-lean bicycles`: the bicycles and riders known by name, and one of them shown."""


def cmd_bicycles(args):
    """Print the catalogue, or with --show one bicycle as read and as simulated."""
    from bike_lean_ros.model import catalog
    if args.show is None:
        if args.rider is not None:
            from bike_lean_ros.model.parameters import ParameterError
            raise ParameterError('--rider: give it with --show NAME')
        lines = catalog.listing()
    else:
        lines = catalog.show(catalog.load_bicycle(args.show, args.rider))
    print('\n'.join(lines))
    return 0
