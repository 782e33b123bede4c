"""``tests/conftest.py``'s SLOWEST_FIRST: files that exist, each once, started first."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parent.parent


def _load_conftest():
    """``tests/conftest.py`` itself: the name ``conftest`` may be another folder's by now
    (pytest imports each folder's conftest.py under that one name)."""
    spec = importlib.util.spec_from_file_location(
        "tests_root_conftest", ROOT / "tests" / "conftest.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


conftest = _load_conftest()


def test_every_slow_file_exists_and_is_named_once():
    names = conftest.SLOWEST_FIRST
    assert len(set(names)) == len(names)
    missing = [name for name in names if not (ROOT / name).is_file()]
    assert not missing, f"moved or renamed: update SLOWEST_FIRST ({missing})"


def test_the_slow_files_go_first_in_their_order_the_rest_as_collected():
    first, second = conftest.SLOWEST_FIRST[:2]
    ids = ["tests/a.py::t1", f"{second}::t", "tests/b.py::t", f"{first}::t2", f"{first}::t1"]
    items = [SimpleNamespace(nodeid=i) for i in ids]
    conftest.pytest_collection_modifyitems(None, None, items)
    assert [i.nodeid for i in items] == [
        f"{first}::t2",
        f"{first}::t1",
        f"{second}::t",
        "tests/a.py::t1",
        "tests/b.py::t",
    ]
