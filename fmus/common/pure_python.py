"""What a hot module reads of ``cython`` when Cython is not installed: it runs as Python.

A model's hot module (``core.py`` with a ``core.pxd`` beside it, :mod:`.native`) is plain Python that Cython
compiles ahead of time. It tests ``cython.compiled`` to take C's ``libm`` functions when compiled and
:mod:`math`'s when not; a host without Cython (an FMU's Python may have only numpy and scipy) imports this
module in its place, so the same source runs unchanged.
"""

#: The module runs as Python.
compiled = False
