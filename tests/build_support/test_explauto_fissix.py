"""The explauto-fissix setuptools plugin (build_support/explauto-fissix) that converts explauto at build time."""

import sys
import textwrap
import warnings

import pytest

explauto_fissix = pytest.importorskip("explauto_fissix", reason="installed by `make install` before explauto")


PY2_MODULE = textwrap.dedent(
    '''\
    from abc import ABCMeta
    import numpy as np
    from helpers import thing


    class Model(object):
        """A model.

        >>> print "doctest", range(2)
        """
        __metaclass__ = ABCMeta

        def f(self, d, x):
            for k, v in d.iteritems():
                print k, v
            return np.sort(x), range(3), d.keys()
    '''
)


def test_fixers_are_lib2to3s_without_fix_sorted():
    names = explauto_fissix.fixer_names()
    assert "fissix.fixes.fix_sorted" not in names
    assert {"fissix.fixes.fix_print", "fissix.fixes.fix_metaclass", "fissix.fixes.fix_import"} <= set(names)
    if sys.version_info < (3, 13):  # stdlib lib2to3 exists: the same fixers, by name
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # lib2to3's own deprecation notice
            from lib2to3.refactor import get_fixers_from_package
        lib2to3 = {n.rsplit(".", 1)[1] for n in get_fixers_from_package("lib2to3.fixes")}
        assert {n.rsplit(".", 1)[1] for n in names} == lib2to3


def test_convert_code_and_doctests(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "helpers.py").write_text("thing = 1\n")
    module = pkg / "model.py"
    module.write_text(PY2_MODULE)
    changed = explauto_fissix.convert([module, pkg / "helpers.py"])
    assert changed == [str(module)]
    src = module.read_text()
    assert "class Model(object, metaclass=ABCMeta):" in src
    assert "from .helpers import thing" in src
    assert "for k, v in d.items():" in src and "print(k, v)" in src
    assert "return np.sort(x), list(range(3)), list(d.keys())" in src  # np.sort(x) kept as it was
    assert '>>> print("doctest", list(range(2)))' in src  # the doctest pass
    compile(src, str(module), "exec")


def test_unwritable_grammar_cache_falls_back_to_a_temporary_dir(tmp_path, monkeypatch):
    import fissix

    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setattr(fissix, "CACHE_DIR", blocker / "cache")
    explauto_fissix.fixer_names()
    assert fissix.CACHE_DIR != blocker / "cache"
    assert fissix.CACHE_DIR.is_dir()


def _dist(name, use_2to3):
    from setuptools.dist import Distribution

    dist = Distribution({"name": name})
    dist.use_2to3 = use_2to3
    dist.setup_requires = ["setuptools_git >= 0.3"]
    return dist


def test_hook_replaces_use_2to3_for_explauto_only():
    hook = explauto_fissix.finalize_distribution_options
    assert hook.order < 0  # before setuptools' own keyword checks (order 0)
    explauto = _dist("explauto", True)
    hook(explauto)
    assert explauto.use_2to3 is False and explauto.setup_requires == []
    assert explauto.cmdclass["build_py"] is explauto_fissix.build_py
    other = _dist("other", True)
    hook(other)
    assert other.use_2to3 is True and "build_py" not in other.cmdclass


def test_hook_is_registered_with_setuptools():
    from importlib.metadata import entry_points

    eps = entry_points(group="setuptools.finalize_distribution_options")
    assert any(ep.value == "explauto_fissix:finalize_distribution_options" for ep in eps)


def test_build_py_converts_the_modules_it_copied(tmp_path, monkeypatch):
    from setuptools.dist import Distribution

    src = tmp_path / "src"
    (src / "pkg").mkdir(parents=True)
    (src / "pkg" / "__init__.py").write_text("from model import Model\n")
    (src / "pkg" / "model.py").write_text(PY2_MODULE)
    monkeypatch.chdir(src)
    dist = Distribution({"name": "explauto", "packages": ["pkg"], "script_name": "setup.py"})
    dist.use_2to3 = True
    explauto_fissix.finalize_distribution_options(dist)
    cmd = dist.get_command_obj("build_py")
    cmd.build_lib = str(tmp_path / "build")
    cmd.compile = False
    cmd.ensure_finalized()
    cmd.run()
    built = tmp_path / "build" / "pkg"
    assert (built / "__init__.py").read_text() == "from .model import Model\n"
    assert "print(k, v)" in (built / "model.py").read_text()
    assert "print k, v" in (src / "pkg" / "model.py").read_text()  # the sources are left alone
