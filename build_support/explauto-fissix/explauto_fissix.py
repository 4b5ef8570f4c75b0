"""setuptools plugin that builds explauto 1.4.0 on any Python 3 (3.10 to 3.14).

Explauto 1.4.0 is an sdist whose ``setup.py`` passes ``use_2to3=True``: setuptools
< 58 ran lib2to3 over the copied modules at build time. setuptools 58 removed
that option and Python 3.13 removed lib2to3. This plugin restores exactly that
step for explauto with fissix, the maintained fork of lib2to3:

* its ``setuptools.finalize_distribution_options`` hook runs before setuptools'
  own check (which rejects ``use_2to3``; hooks run by their ``order``), clears
  ``use_2to3`` and ``setup_requires`` (``setuptools_git``, only used to list
  files when making an sdist), and installs :class:`build_py`;
* :class:`build_py` converts every module it copied with the fixers lib2to3
  had (fissix's extra ``fix_sorted`` is excluded: it turns explauto's
  ``np.sort(x)`` into ``np.sort(key=cmp_to_key(x))``), then runs the doctest
  pass setuptools' 2to3 also ran, before byte-compiling.

Distributions other than explauto are left alone. Install this plugin into the
environment, then build explauto there without build isolation::

    python -m pip install ./build_support/explauto-fissix
    python -m pip install --no-build-isolation explauto==1.4.0
"""

import os
import tempfile
from pathlib import Path

from setuptools.command.build_py import build_py as _build_py

__all__ = ["EXCLUDED_FIXERS", "build_py", "convert", "finalize_distribution_options", "fixer_names"]

#: fissix fixers that lib2to3 (and so setuptools' use_2to3) never had.
EXCLUDED_FIXERS = frozenset({"fissix.fixes.fix_sorted"})


def _use_writable_grammar_cache():
    """Point fissix's grammar-table cache to a temporary dir if the user's cache dir is not writable."""
    import fissix

    cache = Path(fissix.CACHE_DIR)
    try:
        cache.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=cache)
        probe.close()
    except OSError:
        fissix.CACHE_DIR = Path(tempfile.mkdtemp(prefix="fissix-cache-"))


def fixer_names():
    """The fully qualified fissix fixers that setuptools' ``use_2to3`` ran (lib2to3's set)."""
    _use_writable_grammar_cache()
    from fissix.refactor import get_fixers_from_package

    return sorted(set(get_fixers_from_package("fissix.fixes")) - EXCLUDED_FIXERS)


def convert(files):
    """Convert ``files`` in place as setuptools' ``use_2to3`` did: code, then doctests.

    Returns
    -------
    list of str
        The files the code pass changed.
    """
    files = [os.fspath(f) for f in files]
    if not files:
        return []
    # RefactoringTool re-raises the first parse error (log_error), so a failure is not silent.
    from fissix.refactor import RefactoringTool

    tool = RefactoringTool(fixer_names())
    tool.refactor(files, write=True)
    changed = list(tool.files)
    RefactoringTool(fixer_names()).refactor(files, write=True, doctests_only=True)
    return changed


class build_py(_build_py):
    """``build_py`` that runs 2to3 (fissix) over the modules it copied."""

    def initialize_options(self):
        super().initialize_options()
        self._to_convert = []

    def build_module(self, module, module_file, package):
        outfile, copied = super().build_module(module, module_file, package)
        if copied and outfile.endswith(".py"):
            self._to_convert.append(outfile)
        return outfile, copied

    def byte_compile(self, files):
        # build_py.run calls this once, after copying and before compiling.
        convert(self._to_convert)
        self._to_convert = []
        super().byte_compile(files)


def finalize_distribution_options(dist):
    """Replace explauto's ``use_2to3`` by this module's :class:`build_py`."""
    if dist.metadata.name != "explauto" or not getattr(dist, "use_2to3", False):
        return
    dist.use_2to3 = False
    dist.setup_requires = []
    dist.cmdclass["build_py"] = build_py


# Before setuptools' own hooks (order 0), which reject use_2to3.
finalize_distribution_options.order = -100
