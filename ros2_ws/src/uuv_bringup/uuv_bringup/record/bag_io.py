"""The bag's public names under the module name callers used before the split (see __init__)."""

from uuv_bringup import record as _record
from uuv_bringup.record import (  # noqa: F401 - re-exported: __all__ is the package's
    BagError,
    BagWriteError,
    BagWriter,
    CHUNK_SIZE,
    custom_data,
    mark_suspect,
    MCAP_MAGIC,
    METADATA_VERSION,
    one_line,
    qos_metadata,
    qos_profile,
    RawBag,
    read_bag,
    repair_bag,
    set_custom_data,
)

__all__ = list(_record.__all__)  # the same names as the package, listed once there
