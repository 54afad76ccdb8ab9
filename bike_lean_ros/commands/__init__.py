"""
The subcommands of `bike-lean` that run the ROS-free core (cli.py builds the parser).

Each module imports numpy, scipy and numba only inside its commands, once the files and
options are checked, so that a bad input is answered fast.
"""
