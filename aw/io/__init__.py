"""Files: the command line's SYSTEM.json, DESIGN.json, ACT.json, WEIGHT.json, LURE.json and
trace CSVs (``files``), rerun recordings (``recording``) and the book's HTML tables
(``tables``). The names of ``files`` are re-exported here (``from aw.io import load_json``).
"""

from aw.io.files import (
    atomic_write,
    check_output,
    load_json,
    loop_from_system,
    read_channels,
    read_design_compensator,
    read_design_feedthrough,
    read_design_gain,
    read_lure,
    read_system,
    system_dict,
    write_csv,
    write_json,
)

__all__ = ["atomic_write", "check_output", "load_json", "loop_from_system", "read_channels",
           "read_design_compensator", "read_design_feedthrough", "read_design_gain",
           "read_lure", "read_system", "system_dict", "write_csv", "write_json"]
