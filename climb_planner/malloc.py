"""glibc malloc settings that let one plan's freed arrays serve the next, for a whole process.

Imports nothing but ctypes: the settings must be made before any other thread
exists (numpy's BLAS pool starts threads when numpy is imported, rclpy and
Fast DDS many more), because a thread takes its malloc arena when it first
allocates and keeps it. ``climb_planner_node`` makes them first thing
(``entry``); a Python subscriber of ~/trajectory that wants the same calls
``keep_freed_memory()`` before its other imports.
"""

import ctypes

#: (mallopt parameter, value): M_MMAP_MAX 0, every block comes from the heap
#: (none from mmap); M_TRIM_THRESHOLD, up to 256 MiB freed at the top of the
#: heap stay in the process (a plan of N = 10^6 frees ~200 MB); M_ARENA_MAX 1,
#: every thread allocates from that one heap.
MALLOC_SETTINGS = ((-4, 0), (-1, 256 << 20), (-8, 1))


def keep_freed_memory():
    """Let the arrays a plan frees serve the next plan; True if glibc took the settings.

    By default glibc gives a freed block above 128 KiB back to the system (and
    trims the heap), so the next plan's arrays page-fault in afresh; a block
    above 32 MiB (glibc's highest mmap threshold) always comes from a fresh
    mmap (each copy of a 40 MB trajectory, N = 10^6); and a plan runs on any of
    the executor's threads, each with an arena of its own, whose heaps glibc
    gives back whenever one is wholly free, whatever the threshold. With the
    three settings made before the node's threads exist, a plan takes almost
    no page faults (docs/benchmarks.md). The price: memory freed inside the
    heap stays in the process (docs/operations.md says what it levels off at).
    Process-wide: the node makes them for its own process; the library never
    does.
    """
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):        # not glibc
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    taken = [mallopt(parameter, value) for parameter, value in MALLOC_SETTINGS]   # each one
    return taken == [1] * len(MALLOC_SETTINGS)
