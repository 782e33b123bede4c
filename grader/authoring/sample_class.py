"""The demo's sample class: seven students a teacher recognises.

The class: ``reference`` (the reference written into every notebook), ``stubs``
(the notebooks as handed out), and five plausible students:

* ``ada``: good work with three classic slips (``np.argmax`` without random
  tie-breaking, first-visit instead of every-visit Monte Carlo, a wrong hand-worked
  answer);
* ``ben``: plain loops everywhere (full marks for those), but TD(0) without
  gamma and a Q-learning target taken from the current state; his bandits
  notebook is renamed ``Bandits-final.ipynb``;
* ``cleo`` submits a zip; one function loops forever (a timeout), another
  prints a lot and returns None;
* ``dan``: a damaged notebook (not valid JSON), a cell with a syntax error, and
  no exploration notebook at all;
* ``eve`` hands in only the TD notebook, with ben's ``ema`` and ``td0_update``
  renamed, re-commented and laid out anew: the pair the similarity report flags.

Every function a student does not write differently is the reference's, so the
similarity report lists each of them as matching the reference solution, as it
would a leaked one.
"""

from __future__ import annotations

import io
import shutil
import zipfile
from pathlib import Path

import nbformat

from assignments.questions import NOTEBOOKS, TOPICS
from grader.authoring import samples

ADA = {
    "epsilon_greedy": """def epsilon_greedy(Q, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(Q)))
    return int(np.argmax(Q))  # always the first maximum
""",
    "mc_evaluate": """def mc_evaluate(episodes, gamma=1.0, first_visit=False):
    total, count = {}, {}
    for episode in episodes:
        G, returns = 0.0, []
        for s, a, r, s_next in reversed(episode):
            G = r + gamma * G
            returns.append((s, G))
        seen = set()
        for s, G in reversed(returns):
            if s in seen:  # first visit only, whatever first_visit says
                continue
            seen.add(s)
            total[s] = total.get(s, 0.0) + G
            count[s] = count.get(s, 0) + 1
    return {s: total[s] / count[s] for s in total}
""",
}
ADA_ANSWERS = {"ANSWER_EXERCISE_2_1": 0.5}

BEN = {
    "greedy_probability": """def greedy_probability(epsilon, k):
    p = 1 - epsilon
    for _ in range(k):
        p += epsilon / k if _ == 0 else 0.0
    return p
""",
    "td0_update": """def td0_update(V, s, r, s_next, alpha, gamma):
    new = dict(V)
    new[s] = V.get(s, 0.0) + alpha * (r + V.get(s_next, 0.0) - V.get(s, 0.0))  # no gamma
    return new
""",
    "q_learning_update": """def q_learning_update(Q, s, a, r, s_next, terminated, alpha, gamma):
    target = r if terminated else r + gamma * max(Q[s])  # should be Q[s_next]
    Q[s][a] = Q[s][a] + alpha * (target - Q[s][a])
    return Q
""",
    "ema": """def ema(xs, alpha, x0=0.0):
    out, m = [], x0
    for x in xs:
        m = m + alpha * (x - m)
        out.append(m)
    return np.array(out)
""",
}

EVE = {
    "td0_update": """def td0_update(V, s, r, s_next, alpha, gamma):
    # copy first
    table = dict(V)
    table[s] = V.get(s, 0.0) + alpha * (r + V.get(s_next, 0.0)
                                        - V.get(s, 0.0))
    return table
""",
    "ema": """def ema(xs, alpha, x0=0.0):
    result, avg = [], x0  # the running averages
    for value in xs:
        avg = avg + alpha * (value - avg)
        result.append(avg)
    return np.array(result)
""",
}

CLEO = {
    "greedy_probability": """def greedy_probability(epsilon, k):
    p = 0.0
    while p < 1.0:  # never ends
        p = p * 1.0
    return p
""",
    "transition_probs": """def transition_probs(p):
    for i in range(100000):
        print("debug", i)
""",
}


def _zip(folder: Path, target: Path) -> None:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for path in sorted(folder.rglob("*.ipynb")):
            zf.write(path, f"cleo-hw/{path.name}")
    target.write_bytes(buf.getvalue())
    shutil.rmtree(folder)


def build_class(root: Path) -> Path:
    """The sample class under ``root`` (returns the submissions folder)."""
    subs = root / "submissions"
    if subs.exists():
        shutil.rmtree(subs)
    for topic in TOPICS:
        name = NOTEBOOKS[topic]
        samples.write(samples.filled(topic), subs / "reference" / name)
        samples.write(samples.stub_notebook(topic), subs / "stubs" / name)
        samples.write(samples.filled(topic, ADA, ADA_ANSWERS), subs / "ada" / name)
        ben_name = "Bandits-final.ipynb" if topic == "bandits" else name
        samples.write(samples.filled(topic, BEN), subs / "ben" / ben_name)
        samples.write(samples.filled(topic, CLEO), subs / "cleo" / name)
        if topic == "model_based":
            (subs / "dan").mkdir(parents=True, exist_ok=True)
            text = nbformat.writes(samples.filled(topic))
            (subs / "dan" / name).write_text(text[: len(text) // 2])  # a damaged download
        elif topic != "exploration":
            nb = samples.filled(topic)
            if topic == "direct_evaluation":
                nb.cells.append(nbformat.v4.new_code_cell("def broken(:\n    pass\n"))
            samples.write(nb, subs / "dan" / name)
    samples.write(samples.filled("td_learning", EVE), subs / "eve" / NOTEBOOKS["td_learning"])
    _zip(subs / "cleo", subs / "cleo.zip")
    return subs
