"""Optional compilation of the numerical kernels, and where their machine code is cached.

The kernels are written in the subset of Python that numba compiles. When numba
is installed they are compiled with ``nogil=True`` (a long solve does not stop
other Python threads, e.g. a ROS executor answering parameter requests) and
cached on disk, so that a second process loads machine code instead of
compiling again. Without numba, or with ``NUMBA_DISABLE_JIT=1``, the very same
source runs as plain Python: slower, identical results.

The cache (``CACHE_DIRECTORY``) never lives in the installed package and can
never be stale. It is a folder named by a hash of every source file of this
package, the numba version and the Python version: numba itself only notices a
change of the file that defines a kernel, not of a callee inlined from another
file, so any change to any source here selects a new folder (and compiles
afresh). The folder is ``<root>/climb_planner/<key>``, with ``<root>`` the first
writable of ``$NUMBA_CACHE_DIR`` (when the user sets it, it wins),
``$XDG_CACHE_HOME`` or ``~/.cache``, and the temporary directory; with none
writable the kernels are compiled in every process.
"""

import contextlib
import hashlib
import os
import pathlib
import sys
import tempfile

try:
    import numba
    from numba import njit as _njit
except ImportError:  # the kernels then run as plain Python (as NUMBA_DISABLE_JIT=1 tests)
    numba = _njit = None

PACKAGE_DIRECTORY = pathlib.Path(__file__).resolve().parent

#: Why the kernels run as plain Python (a few hundred times slower), or None: compiled.
INTERPRETED_BECAUSE = ('numba is not installed' if _njit is None else
                       'NUMBA_DISABLE_JIT is set' if numba.config.DISABLE_JIT else None)


def cache_key():
    """Return a short hash of this package's sources, the numba and the Python version."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIRECTORY.rglob('*.py')):
        digest.update(path.relative_to(PACKAGE_DIRECTORY).as_posix().encode() + b'\0'
                      + path.read_bytes() + b'\0')
    digest.update(f'numba {getattr(numba, "__version__", None)} python {sys.version}'.encode())
    return digest.hexdigest()[:16]


def _writable(directory):
    """Create ``directory`` if needed; tell whether a file can be written in it."""
    try:
        os.makedirs(directory, exist_ok=True)
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError:
        return False
    return True


def _cache_directory():
    """Return the kernel cache folder (see the module docstring), or None."""
    if _njit is None or numba.config.DISABLE_JIT:
        return None
    roots = [os.environ.get('NUMBA_CACHE_DIR'),
             os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache'),
             os.path.join(tempfile.gettempdir(), f'climb_planner-{os.getuid()}')]
    key = cache_key()
    for root in roots:
        if root and _writable(os.path.join(root, 'climb_planner', key)):
            return os.path.join(root, 'climb_planner', key)
    return None


#: Where compiled kernels are cached (None: not cached, or no numba).
CACHE_DIRECTORY = _cache_directory()


@contextlib.contextmanager
def _numba_cache_dir(directory):
    """Point numba's cache at ``directory`` while kernels are decorated, then restore it.

    numba fixes a kernel's cache folder when the kernel is decorated, from
    ``numba.config.CACHE_DIR``; other numba users in the process keep theirs.
    """
    saved = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = directory
    try:
        yield
    finally:
        numba.config.CACHE_DIR = saved


def kernel(function=None, *, inline=False):
    """Compile ``function`` with numba when available, else return it as is.

    ``@kernel(inline=True)`` inlines ``function`` into its callers at numba's IR
    level: for the functions that take another kernel as an argument (the step
    map of a scheme), or whose callers must specialise them on a constant. Other
    helpers stay ordinary kernels, which LLVM inlines into their callers anyway:
    measured, the same run time, and ~20% less compile time (IR-level inlining
    deep-copies the callee's IR at every call site).
    """
    if function is None:
        return lambda f: kernel(f, inline=inline)
    if _njit is None:
        return function
    # No C-callable wrapper: no kernel is passed around as a first-class function (those
    # passed to an IR-inlined one are resolved when it is compiled); ~2% less compile time.
    options = {'nogil': True, 'error_model': 'numpy', 'inline': 'always' if inline else 'never',
               'no_cfunc_wrapper': True}
    if CACHE_DIRECTORY is None:
        return _njit(**options)(function)
    with _numba_cache_dir(CACHE_DIRECTORY):
        return _njit(cache=True, **options)(function)
