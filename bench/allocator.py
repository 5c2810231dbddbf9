"""The allocator the benchmarks give pointfan's processes, named in their JSON.

The programs' operator new (apps/pointfan/huge_pages.cpp) puts blocks of 4 MiB or more on
transparent huge pages unless the kernel reports its free pages to the host (virtio-balloon
free page reporting, where a huge page's first touch is the slow one); POINTFAN_ALLOCATOR
("system" or "huge-pages") overrides that. The scripts set the variable explicitly to the
machine's default as decided here (the rule of pf::allocator::freePageReporting in
apps/pointfan/huge_pages.h), so that the name they record is the one the process used.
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


def machine_default():
    """HUGE or SYSTEM: what pointfan's programs use here when POINTFAN_ALLOCATOR is unset."""
    return SYSTEM if free_page_reporting() else HUGE
