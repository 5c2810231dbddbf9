"""The allocator the benchmarks give pointfan's processes, named in their JSON.

The programs' operator new (apps/pointfan/huge_pages.cpp) puts blocks of 4 MiB or more on
transparent huge pages where a measurement at its first large block says they pay (fresh huge
pages faster to fault in than 4 KiB pages: pf::allocator::hugePagesPay); POINTFAN_ALLOCATOR
("system" or "huge-pages") overrides that. The scripts measure the same way once
(python/pointfan/machine.py: huge_pages_pay) and set the variable explicitly, so that every
process of a comparison gets the same allocator and the name they record is the one it used.
"""

import importlib.util
import os

HUGE = "huge-pages"
SYSTEM = "system"

# The rule itself lives in the package (python/pointfan/machine.py, pure Python), loaded by its
# path: these scripts run without the compiled module.
_spec = importlib.util.spec_from_file_location(
    "pointfan_machine", os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python",
                                     "pointfan", "machine.py"))
_machine = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_machine)
free_page_reporting = _machine.free_page_reporting
_default = None


def machine_default():
    """HUGE or SYSTEM: what pointfan's programs would choose here with POINTFAN_ALLOCATOR unset,
    measured once per script (huge_pages_pay)."""
    global _default
    if _default is None:
        _default = HUGE if _machine.huge_pages_pay() else SYSTEM
    return _default
