"""
Reports (`core.reports`) as diagnostic_msgs, the ROS convention for status.

Each node publishes its report as one DiagnosticStatus in a DiagnosticArray on
`diagnostics`; `core.reports.read_array` reads them back (here, in bringup and in bags).
"""

from bike_lean_ros.core import reports
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

HARDWARE_ID = 'bike_lean_ros'


def status_of(report, node_name):
    """Return the DiagnosticStatus of `report`, named after the node that reports it."""
    status = DiagnosticStatus(name=reports.status_name(node_name, type(report)),
                              hardware_id=HARDWARE_ID, level=bytes([report.level]),
                              message=report.message)
    status.values = [KeyValue(key=k, value=v) for k, v in reports.to_pairs(report)]
    return status


def array_of(report, node_name, stamp=None):
    """Return a DiagnosticArray of one report, stamped (simulation time) if given."""
    msg = DiagnosticArray(status=[status_of(report, node_name)])
    if stamp is not None:
        msg.header.stamp = stamp
    return msg
