"""The type checker's configuration (setup.cfg's mypy sections) stays in step with the package.

mypy itself runs in ``make test``; in incremental mode it does not warn about a per-module section that
matches no module, so a renamed module would silently drop out of the strict list. These tests catch that.
"""

from __future__ import annotations

import configparser
import fnmatch
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = "explauto_bimanual"


def _config() -> configparser.ConfigParser:
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    return cfg


def _modules() -> set[str]:
    names = set()
    for path in (ROOT / PACKAGE).rglob("*.py"):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        names.add(".".join(parts))
    return names


def _matches(pattern: str, modules: set[str]) -> bool:
    if pattern.endswith(".*"):  # mypy: 'a.b.*' matches a.b and its submodules
        base = pattern[:-2]
        return any(m == base or m.startswith(base + ".") for m in modules)
    return any(fnmatch.fnmatchcase(m, pattern) for m in modules)


def _package_sections(cfg: configparser.ConfigParser) -> dict[str, list[str]]:
    out = {}
    for section in cfg.sections():
        if section.startswith("mypy-"):
            patterns = [p.strip() for p in section[len("mypy-"):].split(",")]
            own = [p for p in patterns if p == PACKAGE or p.startswith(PACKAGE + ".")]
            if own:
                out[section] = own
    return out


def test_every_package_pattern_of_the_mypy_config_names_a_module():
    cfg = _config()
    modules = _modules()
    sections = _package_sections(cfg)
    assert sections, "setup.cfg has no per-module mypy section for %s" % PACKAGE
    stale = {p for patterns in sections.values() for p in patterns if not _matches(p, modules)}
    assert not stale, "mypy sections in setup.cfg name modules that do not exist: %s" % sorted(stale)


def test_strict_section_and_python_version():
    cfg = _config()
    assert cfg["mypy"]["files"].strip() == PACKAGE
    lowest = re.search(r">=\s*(\d+\.\d+)", cfg["options"]["python_requires"]).group(1)
    assert cfg["mypy"]["python_version"].strip() == lowest, "mypy must check the oldest supported Python"
    strict = [s for s in _package_sections(cfg) if cfg[s].get("disallow_untyped_defs", "").strip() == "True"]
    assert len(strict) == 1, "one strict section, listing the finished modules"
    for option in ("disallow_incomplete_defs", "check_untyped_defs"):
        assert cfg[strict[0]][option].strip() == "True"
