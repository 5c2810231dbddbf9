"""The allocator the benchmarks give pointfan's processes, named in their JSON.

The programs' operator new (apps/pointfan/huge_pages.cpp) puts blocks of 4 MiB or more on
transparent huge pages unless the kernel reports its free pages to the host (virtio-balloon
free page reporting, where a huge page's first touch is the slow one); POINTFAN_ALLOCATOR
("system" or "huge-pages") overrides that. The scripts set the variable explicitly to the
machine's default as decided here (the rule of pf::allocator::freePageReporting in
apps/pointfan/huge_pages.h), so that the name they record is the one the process used.
"""

import glob

HUGE = "huge-pages"
SYSTEM = "system"


def free_page_reporting():
    """Whether a virtio-balloon device has feature bit 5 (VIRTIO_BALLOON_F_REPORTING)."""
    for path in glob.glob("/sys/bus/virtio/drivers/virtio_balloon/virtio*/features"):
        try:
            with open(path) as f:
                bits = f.read()
        except OSError:
            continue
        if len(bits) > 5 and bits[5] == "1":
            return True
    return False


def machine_default():
    """HUGE or SYSTEM: what pointfan's programs use here when POINTFAN_ALLOCATOR is unset."""
    return SYSTEM if free_page_reporting() else HUGE
