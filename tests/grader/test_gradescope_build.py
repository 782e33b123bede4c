"""``gradescope build``: setup.sh honours its root, pins what it installs, and the
course's secret can travel with the autograder (one course, one set of hidden cases).

setup.sh is run for real against a fake interpreter that records what it is asked
(``python3 -m venv DIR`` makes a ``DIR/bin/pip`` and ``DIR/bin/python`` that log),
under ``AUTOGRADER_ROOT`` set to a temporary folder: every path it touches must be
under that root.
"""

from __future__ import annotations

import subprocess
import zipfile

import pytest

from grader.commands import gradescope
from grader.engine.judge import secret

FAKE_PYTHON = """#!/bin/sh
echo "python $*" >> "$LOG"
if [ "$1" = "-c" ]; then exit 0; fi
if [ "$1" = "--version" ]; then echo "Python 3.11.9"; exit 0; fi
if [ "$1" = "-m" ] && [ "$2" = "venv" ]; then
  mkdir -p "$3/bin"
  printf '#!/bin/sh\\necho "pip $*" >> "$LOG"\\n' > "$3/bin/pip"
  seen='secret=$RLGRADER_SECRET_FILE cache=$RLGRADER_CACHE'
  printf '#!/bin/sh\\necho "venv-python $* %s" >> "$LOG"\\n' "$seen" > "$3/bin/python"
  chmod +x "$3/bin/pip" "$3/bin/python"
fi
"""


@pytest.fixture
def built(tmp_path, monkeypatch):
    monkeypatch.setenv(secret.ENV_SECRET, "0123456789abcdef0123456789abcdef")
    secret.course_secret.cache_clear()
    yield tmp_path / "gs"
    secret.course_secret.cache_clear()


def test_setup_sh_honours_its_root_and_pins_every_dependency(built, tmp_path):
    gradescope.build(built)
    text = (built / "setup.sh").read_text()
    root = tmp_path / "ag"
    (root / "source").mkdir(parents=True)
    (root / "source" / gradescope.SECRET_FILE).write_text("00\n")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name in ("python3.11",):
        (bin_dir / name).write_text(FAKE_PYTHON)
        (bin_dir / name).chmod(0o755)
    log = tmp_path / "log"
    env = {
        "PATH": f"{bin_dir}:/usr/bin:/bin",
        "AUTOGRADER_ROOT": str(root),
        "LOG": str(log),
    }
    proc = subprocess.run(["/bin/bash", str(built / "setup.sh")], env=env, capture_output=True)
    assert proc.returncode == 0, proc.stderr.decode()
    calls = log.read_text()
    assert f"python -m venv {root}/venv" in calls
    assert f"secret={root}/source/{gradescope.SECRET_FILE} cache={root}/grader-cache" in calls
    assert (root / "grader-cache").is_dir()
    assert oct((root / "source").stat().st_mode & 0o777) == "0o700"
    assert "/autograder" not in calls
    # the only /autograder left is the default of ROOT
    assert text.count("/autograder") == 1 and 'ROOT="${AUTOGRADER_ROOT:-/autograder}"' in text
    (pip,) = [line for line in calls.splitlines() if line.startswith("pip install")]
    specs = [s for s in pip.split() if not s.startswith("-") and s not in ("pip", "install")]
    assert specs and all("==" in s for s in specs), specs  # every version pinned
    assert all(s.split("==")[1] for s in specs)


def test_the_course_secret_travels_only_when_asked(built):
    gradescope.build(built)
    with zipfile.ZipFile(built / "autograder.zip") as zf:
        carried = zf.read(gradescope.SECRET_FILE).decode().strip()
        mode = zf.getinfo(gradescope.SECRET_FILE).external_attr >> 16
    assert carried == f"{secret.course_secret():032x}"  # the same hidden cases as at home
    assert mode & 0o077 == 0
    run = (built / "run_autograder").read_text()
    assert f'RLGRADER_SECRET_FILE="$ROOT/source/{gradescope.SECRET_FILE}"' in run
    # the control: --own-secret leaves it out
    other = built.parent / "own"
    gradescope.build(other, carry_secret=False)
    with zipfile.ZipFile(other / "autograder.zip") as zf:
        assert gradescope.SECRET_FILE not in zf.namelist()
