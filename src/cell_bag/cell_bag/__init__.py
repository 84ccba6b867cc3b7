"""The cell's bag library (no rclpy): rosbag2-compatible MCAP bags and the peaks of the trials
recorded in them.

Modules:
    cell_bag.writer           BagWriter: one rosbag2 folder, one MCAP file, crash-safe flushing
    cell_bag.reader           bag_files, bag_info, iter_messages, iter_decoded, scan_file
    cell_bag.recover          recover_bag: salvage a truncated bag into a complete one
    cell_bag.msg_definitions  full ros2msg definitions from the .msg files on disk
    cell_bag.qos              QosSpec: publisher QoS as rosbag2 stores it
    cell_bag.peaks            extract_peaks: the one peak definition (analysis and twin)
    cell_bag.errors           CellBagError > ConfigError, DefinitionNotFoundError, BagError > TruncatedBagError

Example:
    >>> from cell_bag import BagWriter, iter_decoded              # doctest: +SKIP
    >>> with BagWriter("bags/session") as bag:                    # doctest: +SKIP
    ...     bag.add_topic("/ft_sensor/wrench", "geometry_msgs/msg/WrenchStamped")
    ...     bag.write("/ft_sensor/wrench", cdr_bytes, log_time_ns)
    >>> for raw, msg in iter_decoded("bags/session"):              # doctest: +SKIP
    ...     print(raw.topic, msg.wrench.force.z)
"""
from cell_bag.errors import (BagError, CellBagError, ConfigError, DefinitionNotFoundError,
                             TruncatedBagError)
from cell_bag.msg_definitions import MessageDefinitions
from cell_bag.peaks import COLUMNS, SMOOTHING_S, Peaks, extract_peaks
from cell_bag.qos import QosSpec, parse_qos_profiles, qos_profiles_yaml
from cell_bag.reader import (BagInfo, RawMessage, ScanResult, TopicSummary, bag_files, bag_info,
                             iter_decoded, iter_messages, scan_file)
from cell_bag.recover import RecoverResult, recover_bag
from cell_bag.writer import BagWriter, TopicStats

__all__ = [
    "BagWriter", "TopicStats", "bag_files", "bag_info", "iter_messages", "iter_decoded", "scan_file",
    "BagInfo", "TopicSummary", "RawMessage", "ScanResult", "recover_bag", "RecoverResult",
    "MessageDefinitions", "QosSpec", "parse_qos_profiles", "qos_profiles_yaml",
    "COLUMNS", "SMOOTHING_S", "Peaks", "extract_peaks",
    "CellBagError", "ConfigError", "DefinitionNotFoundError", "BagError", "TruncatedBagError",
]
