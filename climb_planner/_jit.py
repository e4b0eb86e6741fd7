"""Optional ahead-of-use compilation of the numerical kernels.

The kernels are written in the subset of Python that numba compiles. When numba
is installed they are compiled on first use with ``cache=True`` (so a second
process loads machine code from ``__pycache__`` instead of compiling again) and
``nogil=True`` (so a long solve does not stop other Python threads, e.g. a ROS
executor answering parameter requests). Without numba, or with
``NUMBA_DISABLE_JIT=1``, the very same source runs as plain Python: slower,
identical results.
"""

try:
    from numba import njit as _njit
except ImportError:  # the kernels then run as plain Python (as NUMBA_DISABLE_JIT=1 tests)
    _njit = None


def kernel(function=None, *, inline=False):
    """Compile ``function`` with numba when available, else return it as is.

    ``@kernel(inline=True)`` marks a small per-node function that other kernels
    call in their inner loop: numba inlines it into the caller, which saves the
    call and the reference counting of its array arguments.
    """
    if function is None:
        return lambda f: kernel(f, inline=inline)
    if _njit is None:
        return function
    return _njit(cache=True, nogil=True, error_model='numpy',
                 inline='always' if inline else 'never')(function)
