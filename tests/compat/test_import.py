"""Import-time behaviour of the compatibility layer (run in fresh interpreters)."""

import collections
import subprocess
import sys
import textwrap

import numpy
import pytest

from explauto_bimanual import compat


def run_python(code):
    """Run ``code`` in a fresh interpreter; return (returncode, stdout, stderr)."""
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**__import__("os").environ, "MPLBACKEND": "Agg"},
    )
    return proc.returncode, proc.stdout, proc.stderr


def test_applied_and_process_globals_untouched():
    assert compat.is_applied()
    import explauto

    assert explauto.__version__ == compat.EXPLAUTO_VERSION
    # The import-time aliases are removed again; numpy itself is not modified.
    assert not hasattr(collections, "MutableMapping")
    for name in ("float", "int", "object"):
        assert name not in numpy.__dict__
    if int(numpy.__version__.split(".")[0]) >= 2:
        assert "product" not in numpy.__dict__
        assert "NaN" not in numpy.__dict__
    import time

    assert not hasattr(time, "clock")


def test_apply_is_idempotent():
    import explauto

    assert compat.apply() is explauto
    assert compat.apply() is explauto


def test_plain_import_of_explauto_fails_without_the_layer():
    # Documents why the layer exists: on this Python a bare import breaks.
    code, _, err = run_python("import explauto")
    assert code != 0
    assert "MutableMapping" in err or "product" in err


def test_import_after_failed_explauto_import():
    code, out, err = run_python(
        """
        try:
            import explauto
        except Exception:
            pass
        import explauto_bimanual, explauto
        from explauto import Environment
        env = Environment.from_configuration('simple_arm', 'default')
        print(env.update(env.random_motors()[0]).shape)
        """
    )
    assert code == 0, err
    assert out.strip() == "(2,)"


def test_import_twice_and_after_explauto():
    code, out, err = run_python(
        """
        import collections, collections.abc, numpy
        collections.MutableMapping = collections.abc.MutableMapping
        numpy.product = numpy.prod
        import explauto                    # imported first, by hand
        import explauto_bimanual           # then the plugin
        import importlib
        importlib.reload(explauto_bimanual)  # and once more
        import explauto_bimanual.compat as c
        c.apply()
        from explauto import SensorimotorModel, Environment
        env = Environment.from_configuration('simple_arm', 'default')
        sm = SensorimotorModel.from_configuration(env.conf, 'WNN')
        for m in env.random_motors(30):
            sm.update(m, env.update(m))
        print(sm.forward_prediction(m).shape)
        """
    )
    assert code == 0, err
    assert out.strip() == "(2,)"


@pytest.mark.parametrize("version", [(3, 9), (3, 15), (2, 7)])
def test_unsupported_python_message(version):
    with pytest.raises(compat.ExplautoCompatError) as info:
        compat.check_python(version)
    msg = str(info.value)
    assert "3.10 to 3.14" in msg
    assert "%d.%d" % version in msg
    assert "make install PYTHON=" in msg


@pytest.mark.parametrize("version", [(3, 10, 0), (3, 11, 7), (3, 12, 1), (3, 13, 0), (3, 14, 0)])
def test_supported_python_accepted(version):
    compat.check_python(version)


def test_supported_python_agrees_with_the_package_metadata():
    # python_requires, classifiers, this gate and the Makefile's interpreter check say the same.
    import configparser
    import pathlib
    import re

    root = pathlib.Path(__file__).resolve().parents[2]
    cfg = configparser.ConfigParser()
    cfg.read(root / "setup.cfg")
    classified = {
        tuple(int(p) for p in m.groups())
        for m in re.finditer(r"Programming Language :: Python :: (\d+)\.(\d+)", cfg["metadata"]["classifiers"])
    }
    assert classified == set(compat.SUPPORTED_PYTHON)
    lo, hi = compat.SUPPORTED_PYTHON[0], compat.SUPPORTED_PYTHON[-1]
    assert cfg["options"]["python_requires"].replace(" ", "") == ">=%d.%d,<%d.%d" % (lo + (hi[0], hi[1] + 1))
    makefile = (root / "Makefile").read_text()
    assert "(%d, %d) <= sys.version_info[:2] <= (%d, %d)" % (lo + hi) in makefile
    install = (root / "docs" / "install.md").read_text()
    assert "Supported versions: Python %d.%d–%d.%d" % (lo + hi) in install
    assert "CPython %d.%d to %d.%d" % (lo + hi) in (root / "README.md").read_text()


@pytest.mark.parametrize("version", ["1.3.0", "1.4.1", "2.0"])
def test_wrong_explauto_version_message(version):
    with pytest.raises(compat.ExplautoCompatError) as info:
        compat.check_explauto_version(version)
    msg = str(info.value)
    assert "explauto==1.4.0" in msg and version in msg
    assert "build_support/explauto-fissix" in msg and "--no-build-isolation" in msg


def test_missing_explauto_message(monkeypatch):
    import importlib.metadata

    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    with pytest.raises(compat.ExplautoCompatError, match="not installed"):
        compat.check_explauto_version()


def test_halving_rewrite_counts_and_semantics():
    import ast

    source = "def f(self, x):\n    return x[:len(x)/2], self.conf.m_ndims/2, 3/2, len(x)/3\n"
    tree = ast.parse(source)
    tr = compat._HalvingToFloorDiv()
    tree = ast.fix_missing_locations(tr.visit(tree))
    assert tr.count == 2  # len(x)/2 and .m_ndims/2, not 3/2 nor len(x)/3
    ns = {}
    exec(compile(tree, "<t>", "exec"), ns)

    class Conf:
        m_ndims = 6

    class Obj:
        conf = Conf()

    assert ns["f"](Obj(), [1, 2, 3, 4]) == ([1, 2], 3, 1.5, 4 / 3)


def test_halving_rewrite_refuses_unknown_source():
    class Dummy:
        def method(self, x):
            return x[: len(x) // 2]

    with pytest.raises(compat.ExplautoCompatError, match="expected 1 integer halvings, found 0"):
        compat._floor_halving(Dummy, "method", 1)


def test_rewritten_methods_keep_explauto_source_location():
    import inspect

    from explauto.agent.agent import Agent

    func = Agent.choose
    assert func.__wrapped__.__code__.co_filename == func.__code__.co_filename
    assert func.__code__.co_firstlineno == func.__wrapped__.__code__.co_firstlineno
    assert "agent.py" in inspect.getsourcefile(func)


def test_installed_explauto_is_converted():
    compat.check_explauto_converted()


def test_unconverted_classes_are_refused(monkeypatch):
    # ExperimentLog is a plain class, as Environment is when `__metaclass__ = ABCMeta` is left unconverted.
    monkeypatch.setattr(compat, "_ABSTRACT_CLASSES", (("explauto.experiment.log", "ExperimentLog"),))
    with pytest.raises(compat.ExplautoCompatError) as info:
        compat.check_explauto_converted()
    msg = str(info.value)
    assert "without its 2to3 conversion" in msg and "ExperimentLog" in msg
    assert "pip install ./build_support/explauto-fissix" in msg and "--no-build-isolation explauto==1.4.0" in msg


def test_fix_sorted_conversion_is_refused(monkeypatch):
    monkeypatch.setattr(compat, "_SORT_MODULES", ("functools",))  # defines cmp_to_key
    with pytest.raises(compat.ExplautoCompatError, match="fix_sorted"):
        compat.check_explauto_converted()


def test_import_refuses_an_unconverted_explauto(tmp_path):
    # An explauto whose Environment keeps the Python-2 `__metaclass__` line, found first on sys.path.
    import pathlib
    import shutil

    import explauto

    installed = pathlib.Path(explauto.__file__).parent
    copy = tmp_path / "explauto"
    shutil.copytree(installed, copy, ignore=shutil.ignore_patterns("__pycache__"))
    env = copy / "environment" / "environment.py"
    src = env.read_text()
    assert "class Environment(Observable, metaclass=ABCMeta):" in src
    env.write_text(src.replace("class Environment(Observable, metaclass=ABCMeta):",
                               "class Environment(Observable):\n    __metaclass__ = ABCMeta"))
    code, _, err = run_python(
        """
        import sys
        sys.path.insert(0, %r)
        try:
            import explauto_bimanual
        except ImportError as e:
            print(type(e).__name__, e, file=sys.stderr)
            sys.exit(3)
        """ % str(tmp_path)
    )
    assert code == 3, err
    assert "ExplautoCompatError explauto 1.4.0 is installed without its 2to3 conversion" in err
    assert "explauto.environment.environment" in err and "explauto-fissix" in err
