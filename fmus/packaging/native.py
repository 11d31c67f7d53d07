"""Compile the models' hot modules ahead of time with Cython (pure-Python mode) and a C compiler.

A hot module is ``<name>.py`` with ``<name>.pxd`` beside it (:mod:`fmus.common.native`). :func:`compile_module`
translates the ``.py`` to C with Cython (the ``.pxd`` gives the types) in a temporary folder, compiles it
with the C compiler for this interpreter, and writes ``<name>.<EXT_SUFFIX>`` and its stamp beside the source.
Floating point is compiled without contraction (``-ffp-contract=off``) and without fast-math, so the
extension computes what the ``.py`` computes, to the bit.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sysconfig
import tempfile
from pathlib import Path

from ..common.native import source_digest, stamp_path

#: C flags of every hot module: IEEE arithmetic as Python's (no FMA contraction, no fast-math).
CFLAGS = ("-O2", "-fPIC", "-ffp-contract=off", "-fno-fast-math", "-fno-strict-aliasing")


class NativeBuildError(RuntimeError):
    """A hot module could not be compiled."""


def hot_modules(root: Path) -> list[Path]:
    """Every hot module under ``root``: a ``.py`` with a ``.pxd`` beside it, sorted."""
    return sorted(p.with_suffix(".py") for p in Path(root).rglob("*.pxd") if p.with_suffix(".py").is_file())


def compiler() -> list[str]:
    """The C compiler: ``$CC``, else the one this Python was built with, else ``cc`` or ``gcc``."""
    for candidate in (os.environ.get("CC"), sysconfig.get_config_var("CC"), "cc", "gcc"):
        if candidate:
            words = shlex.split(candidate)
            if words and shutil.which(words[0]):
                return words
    raise NativeBuildError("no C compiler found ($CC, cc, gcc)")


def fullname(py: Path, package_root: Path) -> str:
    """The dotted module name of ``py`` under the folder that holds its top-level package."""
    return ".".join(py.relative_to(package_root).with_suffix("").parts)


def compile_module(py: Path, package_root: Path) -> Path:
    """Compile the hot module ``py`` (inside the packages under ``package_root``) for this interpreter.

    Returns the extension module written beside ``py`` (with its stamp); raises NativeBuildError.
    """
    try:
        from Cython.Build.Dependencies import cythonize
    except ImportError as exc:
        raise NativeBuildError(f"Cython is not installed ({exc})") from None
    py, package_root = Path(py).resolve(), Path(package_root).resolve()
    name = fullname(py, package_root)
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    target = py.with_name(py.stem + suffix)
    with tempfile.TemporaryDirectory(prefix="tailsitter_native_") as tmp:
        work = Path(tmp)
        from setuptools import Extension

        ext = Extension(name, [str(py)])
        try:
            (ext,) = cythonize(
                [ext],
                build_dir=str(work),
                compiler_directives={"language_level": 3},
                quiet=True,
                force=True,
            )
        except Exception as exc:  # Cython reports its errors on stderr and raises CompileError
            raise NativeBuildError(f"Cython could not translate {py}: {exc}") from None
        c_file = Path(ext.sources[0])
        include = sysconfig.get_paths()["include"]
        out = work / target.name
        cmd = [*compiler(), *CFLAGS, "-shared", f"-I{include}", str(c_file), "-o", str(out)]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise NativeBuildError(f"{' '.join(cmd[:1])} could not compile {py.name}: {done.stderr.strip()[-2000:]}")
        shutil.move(str(out), target)
    stamp_path(target).write_text(json.dumps({"module": name, "source_sha256": source_digest(py)}, indent=1) + "\n")
    return target


def main() -> None:
    """``python -m fmus.packaging.native [root]``: compile every hot module under ``root`` (default: fmus/) in place."""
    import sys

    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent.parent
    for py in hot_modules(root):
        print(compile_module(py, root.parent))


if __name__ == "__main__":
    main()
