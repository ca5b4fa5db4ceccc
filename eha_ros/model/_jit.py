"""The compiler of the physics: numba's ``njit``, IEEE-exact and cached on disk.

Every block is a plain Python function decorated with ``njit``, and both model kernels
are one loop compiled around each model's step block (``layout.step_kernel``): numba
compiles them to machine code, the blocks inlined into the kernels, and keeps the result
in its cache (the ``__pycache__`` folder beside these sources, or numba's user-wide
cache, ``~/.cache/numba``, where that one is not writable; ``NUMBA_CACHE_DIR`` overrides
both). A cached kernel is valid while every source file of this folder is unchanged:
numba alone would only check the kernel's own file, and miss an edited block. A kernel
closing over its step block is found in the cache by the block's name (numba alone would
key it by a pickle of the block that differs in every process, and never find it).

With ``NUMBA_DISABLE_JIT=1`` in the environment the very same functions run as pure
Python, slowly, and can be stepped through in a debugger.
"""

import functools
import glob
import hashlib
import os
from typing import Callable, Union

import numba
from numba.core import caching, serialize
from numba.core.dispatcher import Dispatcher

__all__ = ['JIT_ENABLED', 'njit']

JIT_ENABLED = not numba.config.DISABLE_JIT
_SOURCES = os.path.dirname(os.path.abspath(__file__))


@functools.lru_cache(maxsize=None)
def _digest(stamps):
    """Return the SHA-256 of the model's sources, known by their (path, mtime, size)."""
    digest = hashlib.sha256()
    for path, _, _ in stamps:
        with open(path, 'rb') as stream:
            digest.update(os.path.basename(path).encode() + b'\0' + stream.read())
    return digest.hexdigest()


def _sources_stamp():
    """Return a digest of every Python source of this folder (the physics layer)."""
    paths = sorted(glob.glob(os.path.join(_SOURCES, '*.py')))
    stamps = []
    for path in paths:
        stat = os.stat(path)
        stamps.append((path, stat.st_mtime_ns, stat.st_size))
    return _digest(tuple(stamps))


class _AllSourcesStamp:
    """A cache locator mixin: the cache is fresh while all the model's sources are."""

    def get_source_stamp(self):
        return _sources_stamp()


class _InTreeLocator(_AllSourcesStamp, caching.InTreeCacheLocator):
    pass


class _UserProvidedLocator(_AllSourcesStamp, caching.UserProvidedCacheLocator):
    pass


class _UserWideLocator(_AllSourcesStamp, caching.UserWideCacheLocator):
    pass


class _CacheImpl(caching.CompileResultCacheImpl):
    _locator_classes = [_UserProvidedLocator, _InTreeLocator, _UserWideLocator]


def _sha256(data):
    return hashlib.sha256(data).hexdigest()


def _closure_key(value):
    """Return what stands for ``value``, a variable a function closes over, in its cache key.

    A compiled function by its module and name: numba would pickle it, with an identifier
    drawn anew in every process. Its code is covered by the sources' stamp.
    """
    if isinstance(value, Dispatcher):
        return ('compiled', value.py_func.__module__, value.py_func.__qualname__)
    return value


class _FunctionCache(caching.FunctionCache):
    _impl_class = _CacheImpl

    def _index_key(self, sig, codegen):
        """Return numba's key of ``sig``: bytecode and closure hashed, ``_closure_key``'s way.

        So that a function closing over a compiled one (``layout.step_kernel``) is found
        in the cache by the next process.
        """
        function = self._py_func
        closure = b''
        if function.__closure__ is not None:
            closure = serialize.dumps(tuple(
                _closure_key(cell.cell_contents) for cell in function.__closure__))
        return (sig, codegen.magic_tuple(),
                (_sha256(function.__code__.co_code), _sha256(closure)))


def njit(*signatures: Union[Callable, tuple], inline: str = 'always') -> Callable:
    """Compile a function with numba: no fast-math, cached on disk with the model's sources.

    Used bare (``@njit``) for a block: compiled when first used, inlined into its caller.
    With ``signatures`` (tuples of numba types) for a kernel: compiled, or loaded from the
    cache, at once, and then accepting only arguments convertible to one of them. A kernel
    releases the GIL while it runs (replay steps one window in a thread while it reads the
    next).
    """
    if len(signatures) == 1 and callable(signatures[0]):
        return njit(inline=inline)(signatures[0])

    def compile_(function):
        dispatcher = numba.njit(inline=inline if not signatures else 'never',
                                nogil=bool(signatures))(function)
        if not JIT_ENABLED:
            return dispatcher  # the Python function itself
        try:
            dispatcher._cache = _FunctionCache(dispatcher.py_func)
        except RuntimeError:  # no writable cache folder (e.g. run from a zip): not cached
            pass
        for signature in signatures:
            dispatcher.compile(signature)
        if signatures:
            dispatcher.disable_compile()
        return dispatcher
    return compile_
