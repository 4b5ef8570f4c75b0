"""The end-to-end benchmark times the version it is given, not the tree it is started from."""

import os

import pytest

from benchmarks.end_to_end import check_imports_tree

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_a_version_process_imports_its_own_tree(tmp_path, monkeypatch):
    # started from a directory holding another copy of the package (as from a checkout): ``python -m`` / ``-c``
    # put the working directory before PYTHONPATH, so that copy would be timed unless the process runs elsewhere
    other = tmp_path / "checkout"
    (other / "explauto_bimanual").mkdir(parents=True)
    (other / "explauto_bimanual" / "__init__.py").write_text("")
    monkeypatch.chdir(other)
    check_imports_tree(REPO)
    with pytest.raises(RuntimeError, match="imports"):
        check_imports_tree(str(tmp_path / "empty"))  # no package there: another one would be timed instead
