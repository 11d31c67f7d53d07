"""Install the project and compile the models' hot modules (issue #26).

The metadata are in pyproject.toml; this file adds one build step. Each hot module (``fmus/**/<name>.py``
with ``<name>.pxd`` beside it) is an extension module, which :class:`BuildHotModules` compiles with
:mod:`fmus.packaging.native` (Cython in pure-Python mode, the flags and the stamp that ``tailsitter build``
uses, its cache of compiled extensions): an editable install (``pip install -e .``, scripts/setup.sh) writes
each extension and its stamp beside its source, so a re-install after a hot module changed compiles it
again and :mod:`fmus.common.native` never takes a stale one. A hot module that cannot compile (no Cython,
no C compiler) is named on stderr and runs as Python; the install goes on.
"""

from __future__ import annotations

import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from fmus.packaging import native  # noqa: E402 - the project's own compiler (standard library only)


class BuildHotModules(build_ext):
    """``build_ext`` for the hot modules: in place (editable install, ``--inplace``) or into the build folder."""

    def run(self) -> None:
        root = HERE if self.inplace else Path(self.build_lib).resolve()
        self._written: list[str] = []
        for ext in self.extensions:
            py = root.joinpath(*ext.name.split(".")).with_suffix(".py")
            try:
                extension = native.compile_module(py, root)
            except native.NativeBuildError as exc:
                print(f"setup.py: {ext.name} will run as Python: {exc}", file=sys.stderr)
                continue
            print(f"setup.py: compiled {extension.relative_to(root)}", file=sys.stderr)
            self._written += [str(extension), str(native.stamp_path(extension))]

    def get_outputs(self) -> list[str]:
        return [] if self.inplace else list(getattr(self, "_written", []))

    def get_output_mapping(self) -> dict[str, str]:
        return {}


HOT = [Extension(native.fullname(py, HERE), [str(py.relative_to(HERE))]) for py in native.hot_modules(HERE / "fmus")]

setup(ext_modules=HOT, cmdclass={"build_ext": BuildHotModules})
