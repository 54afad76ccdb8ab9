"""`python -m bike_lean_ros.bringup`: the entry point, as `bike-lean-bringup`."""

from bike_lean_ros.bringup.main import entry

entry()
