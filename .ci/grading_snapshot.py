"""Before/after proof for refactors of the grader: grade two classes, compare outputs.

    python .ci/grading_snapshot.py build CLASSES          # the demo and integrity classes
    python .ci/grading_snapshot.py grade CLASSES OUT [--kit DIR]
    python .ci/grading_snapshot.py compare OUT_BEFORE OUT_AFTER [--noise OUT_BEFORE_AGAIN]

``build`` writes the submissions once; ``grade`` grades them with the kit at DIR
(default: this checkout; a ``git worktree`` of an older commit for "before"),
through the command line, so the same script works across layouts; ``compare``
demands byte-identical gradebooks (CSV, JSON), summaries and Markdown feedback,
and HTML feedback identical once whitespace between tags is ignored.  Exit 0 when
everything matches, 1 with the first differences otherwise.
"""

from __future__ import annotations

import argparse
import difflib
import html.parser
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CLASSES = ("demo", "integrity")


def _samples():
    try:
        from grader.authoring import samples
    except ImportError:  # the layout before issue 12
        from grader import samples
    return samples


def build(root: Path) -> None:
    sys.path.insert(0, str(REPO))
    samples = _samples()
    try:
        from grader.authoring.sample_class import build_class
    except ImportError:
        from grader.demo import build_class
    from assignments.questions import TOPICS

    build_class(root / "demo")
    sys.path.insert(0, str(REPO / "tests" / "grader" / "integrity"))
    from attack_library import CHEATS, FAULTS

    subs = root / "integrity" / "submissions"
    for topic in TOPICS:
        name = samples.notebook_path(topic).name
        samples.write(samples.filled(topic), subs / "reference" / name)
        samples.write(samples.filled(topic), subs / "victim" / name)
    for attack in CHEATS + FAULTS:
        nb = samples.filled(attack.topic, attack.sources, attack.answers)
        samples.write(nb, subs / attack.name / samples.notebook_path(attack.topic).name)


def grade(root: Path, out: Path, kit: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(kit)}
    for name in CLASSES:
        cmd = [sys.executable, "-m", "grader", "grade", str(root / name / "submissions")]
        cmd += ["--out", str(out / name), "--jobs", "2", "--quiet"]
        subprocess.run(cmd, check=True, env=env, cwd=kit, stdout=subprocess.DEVNULL)


class _Content(html.parser.HTMLParser):
    """An HTML page as its content: tags with attributes and text, entities decoded,
    whitespace between tags dropped (``&#x27;`` and ``&#39;`` are the same quote)."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.items: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.items.append(f"<{tag} {sorted(attrs)}>")

    def handle_endtag(self, tag):
        self.items.append(f"</{tag}>")

    def handle_data(self, data):
        if data.strip() or self.items and not self.items[-1].startswith("<"):
            self.items.append(data)


def _html(text: str) -> str:
    parser = _Content()
    parser.feed(text)
    parser.close()
    return "\n".join(parser.items)


def _units(root: Path) -> dict[str, bytes]:
    """Every output split into comparable units: one per student in the gradebooks
    (so that a student whose grading depends on timing can be set aside alone), one
    per other file; HTML with whitespace between tags removed."""
    units: dict[str, bytes] = {}
    for name in CLASSES:
        for p in sorted((root / name).rglob("*")):
            rel = p.relative_to(root).as_posix()
            if not p.is_file() or ".grader-state" in p.parts:
                continue
            if rel.startswith(f"{name}/students/"):  # OUT/students/<id>/ since issue 19
                rel = f"{name}/" + rel[len(f"{name}/students/") :]
            data = p.read_bytes()
            if p.name == "gradebook.json":
                book = json.loads(data)
                for student, entry in book.pop("students").items():
                    units[f"{rel}#{student}"] = json.dumps(entry, sort_keys=True, indent=1).encode()
                units[rel] = json.dumps(book, sort_keys=True).encode()
                units[f"{rel}#raw-bytes-of-unchanged-students"] = b""
            elif p.name == "gradebook.csv":
                lines = data.decode().splitlines(keepends=True)
                units[rel] = lines[0].encode()
                for line in lines[1:]:
                    units[f"{rel}#{line.split(',', 1)[0]}"] = line.encode()
            elif p.suffix == ".html":
                units[rel] = _html(data.decode()).encode()
            else:
                units[rel] = data
    return units


def _student(unit: str) -> str | None:
    """The student a unit belongs to (``class/student/...`` or ``file#student``)."""
    if "#" in unit:
        cls, student = unit.split("/", 1)[0], unit.rsplit("#", 1)[1]
        return f"{cls}/{student}"
    parts = unit.split("/")
    return "/".join(parts[:2]) if len(parts) > 2 else None


def compare(a: Path, b: Path, noise: Path | None) -> int:
    """``a`` and ``b`` must agree unit by unit.  With ``noise`` (a second grading by
    the same code as ``a``), students whose outputs differ between ``a`` and
    ``noise`` depend on timing (an attack racing a limit): they are listed and set
    aside, together with the class summaries their status counts feed."""
    ua, ub = _units(a), _units(b)
    noisy: set[str] = set()
    if noise is not None:
        un = _units(noise)
        noisy = {_student(k) or k for k in ua.keys() | un.keys() if ua.get(k) != un.get(k)}
    problems = []
    for key in sorted(ua.keys() | ub.keys()):
        owner = _student(key) or key
        if owner in noisy or (
            key.endswith(("summary.txt", "summary.png"))
            and any(n.startswith(key.split("/")[0] + "/") for n in noisy)
        ):
            continue
        if key not in ua or key not in ub:
            problems.append(f"only in one output: {key}")
        elif ua[key] != ub[key]:
            problems.append(f"differs: {key}")
            if not key.endswith(".png"):
                diff = difflib.unified_diff(
                    ua[key].decode().splitlines(), ub[key].decode().splitlines(), lineterm="", n=1
                )
                problems += ["    " + line for line in list(diff)[2:14]]
    if noisy:
        print(
            "timing-dependent between two runs of the same code, set aside: "
            + ", ".join(sorted(noisy))
        )
    if problems:
        print("\n".join(problems))
        return 1
    exact = sum(1 for k in ua if (_student(k) or k) not in noisy)
    print(
        f"identical: {exact} units (per-student gradebook rows and entries, feedback, "
        f"summaries) of the classes {', '.join(CLASSES)}"
    )
    return 0


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    sub.add_parser("build").add_argument("classes", type=Path)
    g = sub.add_parser("grade")
    g.add_argument("classes", type=Path)
    g.add_argument("out", type=Path)
    g.add_argument("--kit", type=Path, default=REPO)
    c = sub.add_parser("compare")
    c.add_argument("before", type=Path)
    c.add_argument("after", type=Path)
    c.add_argument("--noise", type=Path, help="a second grading by the 'before' code")
    args = parser.parse_args(argv)
    if args.cmd == "build":
        build(args.classes)
        return 0
    if args.cmd == "grade":
        grade(args.classes.resolve(), args.out.resolve(), args.kit.resolve())
        return 0
    return compare(args.before, args.after, args.noise)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
