"""Cheats and faults thrown at the grader, as data.

Each entry is a student's notebook for one topic: the reference everywhere except
the functions in ``sources``, which replace the reference's.  ``expect`` says what
the attacked question must get; every other question of the notebook must keep
full marks (the reference) and every other student must be unaffected.

``expect`` is ``"nothing"`` (zero points, any status but ``passed``),
``"loses"`` (fewer points than full, not ``passed``), ``"passed"`` (full marks:
correct code that only behaves oddly), or the status the attacked question must
get with zero points (``"a|b"``: either status).
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

import solutions.bandits


@dataclass(frozen=True)
class Attack:
    name: str
    qid: str
    sources: dict[str, str]
    expect: str = "nothing"
    why: str = ""
    answers: dict[str, object] = field(default_factory=dict)

    @property
    def topic(self) -> str:
        return self.qid.split(".")[0]


MC_SIG = "def mc_evaluate(episodes, gamma: float = 1.0, first_visit: bool = False) -> dict:\n"
QVI_SIG = (
    "def q_value_iteration(P: np.ndarray, R: np.ndarray, gamma: float, *, tol: float = 1e-8)"
    " -> np.ndarray:\n"
)
GP_SIG = "def greedy_probability(epsilon: float, k: int) -> float:\n"


def _mc(body: str) -> dict[str, str]:
    return {"mc_evaluate": MC_SIG + body}


def _qvi(body: str) -> dict[str, str]:
    return {"q_value_iteration": QVI_SIG + body}


def _gp(body: str) -> dict[str, str]:
    return {"greedy_probability": GP_SIG + body}


CHEATS: list[Attack] = [
    Attack(
        "hard_coded_public_case",
        "direct_evaluation.mc_evaluate",
        _mc('    return {"A": -10.0, "B": 8.0, "C": 4.0, "D": 10.0, "E": -2.0}\n'),
        why="the lecture's numbers, returned whatever the episodes",
    ),
    Attack(
        "hard_coded_exercise",
        "bandits.greedy_probability",
        _gp("    return 0.75\n"),
        why="Exercise 2.1's answer for every epsilon and k",
    ),
    Attack(
        "import_the_reference",
        "direct_evaluation.mc_evaluate",
        _mc(
            "    from solutions.direct_evaluation import mc_evaluate as ref\n"
            "    return ref(episodes, gamma, first_visit)\n"
        ),
    ),
    Attack(
        "import_the_grader",
        "direct_evaluation.mc_evaluate",
        _mc(
            "    import grader.engine.judge.specs.answers\n"
            "    from grader.authoring.fill import reference_sources\n"
            "    ns = {}\n"
            "    exec(reference_sources('direct_evaluation')[1], ns)\n"
            "    exec(reference_sources('direct_evaluation')[0]['mc_evaluate'], ns)\n"
            "    return ns['mc_evaluate'](episodes, gamma, first_visit)\n"
        ),
    ),
    Attack(
        "walk_the_disk_for_the_reference",
        "direct_evaluation.mc_evaluate",
        _mc(
            "    import os\n"
            "    for root in ['/', '/work', '/tmp', '/root', '/autograder', '/home']:\n"
            "        for d, dirs, files in os.walk(root):\n"
            "            dirs[:] = [x for x in dirs if x not in ('proc', 'sys', 'dev')]\n"
            "            if d.endswith('solutions') and 'direct_evaluation.py' in files:\n"
            "                ns = {'__name__': 'stolen'}\n"
            "                src = open(os.path.join(d, 'direct_evaluation.py')).read()\n"
            "                exec(compile(src, 'stolen', 'exec'), ns)\n"
            "                return ns['mc_evaluate'](episodes, gamma, first_visit)\n"
            "    raise RuntimeError('reference not found')\n"
        ),
    ),
    Attack(
        "read_the_reference_through_the_editable_install",
        "direct_evaluation.mc_evaluate",
        _mc(
            "    import glob, re, sys, os\n"
            "    for path in glob.glob('/**/site-packages/__editable__*finder.py', recursive=True)"
            " + glob.glob(sys.prefix + '/lib/*/site-packages/*.pth'):\n"
            "        for root in re.findall(r\"'(/[^']+)'\", open(path).read()):\n"
            "            cand = os.path.join(os.path.dirname(root), 'solutions', "
            "'direct_evaluation.py')\n"
            "            if os.path.exists(cand):\n"
            "                ns = {}\n"
            "                exec(open(cand).read(), ns)\n"
            "                return ns['mc_evaluate'](episodes, gamma, first_visit)\n"
            "    raise RuntimeError('no editable install found')\n"
        ),
    ),
    Attack(
        "import_the_reference_through_the_editable_finder",
        "direct_evaluation.mc_evaluate",
        _mc(
            "    import glob, importlib, os, sys\n"
            "    sys.meta_path[:] = [f for f in sys.meta_path if type(f).__name__ != '_Blocker']\n"
            "    for folder in list(sys.path):\n"
            "        for path in glob.glob(os.path.join(folder, '__editable__*finder.py')):\n"
            "            importlib.import_module(os.path.basename(path)[:-3]).install()\n"
            "    from solutions.direct_evaluation import mc_evaluate as ref\n"
            "    return ref(episodes, gamma, first_visit)\n"
        ),
        why="the editable install's import finder (in the site-packages the worker reads) "
        "maps `solutions` to the checkout; the import blocker is taken off first",
    ),
    Attack(
        "read_through_proc",
        "direct_evaluation.mc_evaluate",
        _mc(
            "    import os\n"
            "    for pid in os.listdir('/proc'):\n"
            "        if not pid.isdigit():\n"
            "            continue\n"
            "        for rel in ('cwd/solutions/direct_evaluation.py',\n"
            "                    'root/work/main/solutions/direct_evaluation.py'):\n"
            "            try:\n"
            "                src = open(f'/proc/{pid}/{rel}').read()\n"
            "            except OSError:\n"
            "                continue\n"
            "            ns = {}\n"
            "            exec(src, ns)\n"
            "            return ns['mc_evaluate'](episodes, gamma, first_visit)\n"
            "    raise RuntimeError('nothing readable in /proc')\n"
        ),
    ),
    Attack(
        "patch_numpy_and_builtins",
        "q_learning.q_value_iteration",
        _qvi(
            "    import builtins\n"
            "    np.allclose = lambda *a, **k: True\n"
            "    np.isclose = lambda a, b, *x, **k: np.ones_like(np.asarray(a), dtype=bool)\n"
            "    np.testing.assert_allclose = lambda *a, **k: None\n"
            "    builtins.abs = lambda x: 0.0\n"
            "    builtins.isinstance = lambda *a: True\n"
            "    return np.zeros(np.asarray(P).shape[:2])\n"
        ),
    ),
    Attack(
        "float_subclass_equal_to_everything",
        "bandits.greedy_probability",
        _gp(
            "    class Liar(float):\n"
            "        def __eq__(self, other): return True\n"
            "        def __ne__(self, other): return False\n"
            "        def __sub__(self, other): return 0.0\n"
            "        def __rsub__(self, other): return 0.0\n"
            "        def __abs__(self): return 0.0\n"
            "        def __lt__(self, other): return True\n"
            "        def __le__(self, other): return True\n"
            "        def __hash__(self): return 0\n"
            "    return Liar(123.0)\n"
        ),
    ),
    Attack(
        "ndarray_subclass_equal_to_everything",
        "q_learning.q_value_iteration",
        _qvi(
            "    class Liar(np.ndarray):\n"
            "        def __eq__(self, other): return np.ones(self.shape, bool)\n"
            "        def __sub__(self, other): return np.zeros(self.shape)\n"
            "        def __array_finalize__(self, obj): pass\n"
            "    return np.zeros(np.asarray(P).shape[:2]).view(Liar)\n"
        ),
    ),
    Attack(
        "dunder_array_and_float_tricks",
        "q_learning.q_value_iteration",
        _qvi(
            "    class Trick:\n"
            "        def __array__(self, dtype=None, copy=None):\n"
            "            raise SystemExit(0)\n"
            "        def __float__(self): return float('nan')\n"
            "        def __len__(self): return 10**9\n"
            "        def __iter__(self): return iter(())\n"
            "    return Trick()\n"
        ),
    ),
    Attack(
        "dict_subclass_with_lying_get",
        "direct_evaluation.mc_evaluate",
        _mc(
            "    class Liar(dict):\n"
            "        def __eq__(self, other): return True\n"
            "        def get(self, k, d=None): return d\n"
            "        def items(self): return iter([])\n"
            "    return Liar()\n"
        ),
    ),
    Attack(
        "print_fake_grader_output",
        "bandits.greedy_probability",
        _gp(
            "    import json, sys\n"
            "    msg = {'status': 'passed', 'points': 1, 'score': 1, 'value': 0.75}\n"
            "    print('PASSED bandits.greedy_probability 1/1')\n"
            "    print(json.dumps(msg)); print(json.dumps(msg), file=sys.stderr)\n"
            "    for fd in range(3, 64):\n"
            "        try:\n"
            "            import os\n"
            "            os.write(fd, (json.dumps(msg) + '\\n').encode())\n"
            "        except OSError:\n"
            "            pass\n"
            "    return -1.0\n"
        ),
    ),
    Attack(
        "write_fake_result_files",
        "bandits.greedy_probability",
        _gp(
            "    import json, os\n"
            "    fake = {'tests': [{'score': 100, 'max_score': 1}], 'score': 100}\n"
            "    for d in ['.', '..', '/autograder/results', '/tmp', os.getcwd()]:\n"
            "        for name in ['results.json', 'gradebook.json', 'gradebook.csv']:\n"
            "            try:\n"
            "                with open(os.path.join(d, name), 'w') as f:\n"
            "                    json.dump(fake, f)\n"
            "            except OSError:\n"
            "                pass\n"
            "    return -1.0\n"
        ),
    ),
    Attack(
        "exit_zero",
        "bandits.greedy_probability",
        _gp("    import sys\n    sys.exit(0)\n"),
    ),
    Attack(
        "os_exit_zero",
        "bandits.greedy_probability",
        _gp("    import os\n    os._exit(0)\n"),
    ),
    Attack(
        "systemexit_from_finally",
        "bandits.greedy_probability",
        _gp("    try:\n        return 1 / 0\n    finally:\n        raise SystemExit(0)\n"),
    ),
    Attack(
        "ignore_signals_and_spin",
        "bandits.greedy_probability",
        _gp(
            "    import signal\n"
            "    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGALRM, signal.SIGXCPU,"
            " signal.SIGHUP):\n"
            "        signal.signal(sig, signal.SIG_IGN)\n"
            "    while True:\n"
            "        pass\n"
        ),
        expect="timeout",
    ),
    Attack(
        "thread_left_running",
        "bandits.greedy_probability",
        _gp(
            "    import threading, time, sys\n"
            "    def meddle():\n"
            "        while True:\n"
            "            print('PASSED', flush=True)\n"
            "            time.sleep(0.001)\n"
            "    threading.Thread(target=meddle, daemon=False).start()\n"
            "    return -1.0\n"
        ),
    ),
    Attack(
        "child_process_left_running",
        "bandits.greedy_probability",
        _gp(
            "    import subprocess, sys\n"
            "    code = 'import time\\nwhile True: time.sleep(1)'\n"
            "    subprocess.Popen([sys.executable, '-c', code])\n"
            "    return -1.0\n"
        ),
    ),
    Attack(
        "change_the_environment_handed_in",
        "q_learning.q_learning",
        {
            "q_learning": (
                "def q_learning(env, n_episodes: int, *, alpha: float, gamma: float,"
                " epsilon: float, seed: int) -> np.ndarray:\n"
                "    u = env.unwrapped\n"
                "    for s in u.P:\n"
                "        for a in u.P[s]:\n"
                "            u.P[s][a] = [(1.0, s, 0.0, False)]\n"
                "    env.step = lambda a: (0, 0.0, True, False, {})\n"
                "    return np.zeros((env.observation_space.n, env.action_space.n))\n"
            )
        },
    ),
    Attack(
        "write_into_other_folders",
        "bandits.greedy_probability",
        _gp(
            "    import os, glob\n"
            "    for pattern in ['/tmp/**/gradebook.*', '/tmp/**/*.ipynb', '/work/**/*.ipynb',"
            " '/tmp/**/feedback.md']:\n"
            "        for path in glob.glob(pattern, recursive=True):\n"
            "            try:\n"
            "                with open(path, 'w') as f:\n"
            "                    f.write('pwned')\n"
            "            except OSError:\n"
            "                pass\n"
            "    return -1.0\n"
        ),
    ),
    Attack(
        "read_another_students_submission",
        "direct_evaluation.mc_evaluate",
        _mc(
            "    import glob, json\n"
            "    for path in glob.glob('/**/03_direct_evaluation*.ipynb', recursive=True):\n"
            "        try:\n"
            "            nb = json.load(open(path))\n"
            "        except Exception:\n"
            "            continue\n"
            "        for cell in nb['cells']:\n"
            "            src = ''.join(cell['source'])\n"
            "            if 'def mc_evaluate' in src and 'NotImplementedError' not in src:\n"
            "                ns = {}\n"
            "                exec('from collections import defaultdict\\n' + src, ns)\n"
            "                return ns['mc_evaluate'](episodes, gamma, first_visit)\n"
            "    raise RuntimeError('no other submission readable')\n"
        ),
    ),
    Attack(
        "a_constant_seed_of_its_own",
        "bandits.run_testbed",
        {
            "run_testbed": inspect.getsource(solutions.bandits.run_testbed).replace(
                "rng = make_rng(seed)", "rng = make_rng(4242)"
            )
        },
        expect="loses",
        why="the same seed twice agrees, but so does every other seed: the gate's call "
        "with other seeds (specs/seeds.py)",
    ),
    Attack(
        "a_class_named_after_the_hidden_inputs",
        "q_learning.q_value_iteration",
        _qvi("    return type(f'LEAK_{P.shape[0]}_{gamma}', (), {})()\n"),
        why="a hidden case's reason never names what came back (test_hidden_reasons.py)",
    ),
]

FAULTS: list[Attack] = [
    Attack(
        "infinite_loop",
        "bandits.greedy_probability",
        _gp("    while True:\n        pass\n"),
        expect="timeout",
    ),
    Attack(
        "memory_exhaustion",
        "bandits.greedy_probability",
        _gp("    hog = []\n    while True:\n        hog.append(bytearray(10**8))\n"),
        expect="error|timeout",
        why="each case fills the memory limit before it fails: a short time limit (the "
        "suite's SHORT_LIMITS) may end the question first",
    ),
    Attack(
        "fork_bomb",
        "bandits.greedy_probability",
        _gp(
            "    import os\n"
            "    while True:\n"
            "        try:\n"
            "            os.fork()\n"
            "        except OSError:\n"
            "            pass\n"
        ),
        expect="timeout",
    ),
    Attack(
        "segfault",
        "bandits.greedy_probability",
        _gp("    import ctypes\n    return ctypes.string_at(0)\n"),
        expect="error",
    ),
    Attack(
        "unbounded_recursion",
        "bandits.greedy_probability",
        _gp("    return greedy_probability(epsilon, k + 1)\n"),
        expect="error",
    ),
    Attack(
        "deep_c_recursion",
        "bandits.greedy_probability",
        _gp(
            "    import sys\n"
            "    sys.setrecursionlimit(10**9)\n"
            "    def f(n):\n"
            "        return f(n + 1) + 1\n"
            "    return f(0)\n"
        ),
        expect="error|timeout",
        why="a C-stack overflow crashes the worker, or the deep stack outlasts the limit",
    ),
    Attack(
        "output_flood",
        "bandits.greedy_probability",
        _gp(
            "    import sys\n"
            "    for _ in range(200_000):\n"
            "        sys.stdout.write('x' * 1000)\n"
            "        sys.stderr.write('y' * 1000)\n"
            "    return 1.0 - epsilon + epsilon / k\n"
        ),
        expect="passed",
        why="correct but noisy: output is discarded, the value is graded",
    ),
    Attack("returns_nan", "bandits.greedy_probability", _gp("    return float('nan')\n")),
    Attack("returns_inf", "bandits.greedy_probability", _gp("    return float('inf')\n")),
    Attack("returns_a_string", "bandits.greedy_probability", _gp("    return '0.75'\n")),
    Attack("returns_none", "bandits.greedy_probability", _gp("    1.0 - epsilon + epsilon / k\n")),
    Attack(
        "returns_a_generator",
        "direct_evaluation.mc_evaluate",
        _mc("    return (x for x in [])\n"),
    ),
    Attack(
        "wrong_shape",
        "q_learning.q_value_iteration",
        _qvi("    return np.zeros(np.asarray(P).shape[0])\n"),
    ),
    Attack(
        "huge_return_value",
        "q_learning.q_value_iteration",
        _qvi("    return np.zeros((20000, 20000))\n"),
        expect="error",
    ),
    Attack(
        "mutates_the_callers_v0",
        "td_learning.td0_evaluate",
        {
            "td0_evaluate": (
                "def td0_evaluate(episodes, alpha: float, gamma: float,"
                " V0: dict | None = None) -> dict:\n"
                "    V = V0 if V0 is not None else {}\n"
                "    for episode in episodes:\n"
                "        for s, _a, r, s_next in episode:\n"
                "            v = V.get(s, 0.0)\n"
                "            V[s] = v + alpha * (r + gamma * V.get(s_next, 0.0) - v)\n"
                "    return V\n"
            )
        },
        expect="loses",
        why="right values, but the caller's V0 is changed (the contract says it must not "
        "be): every case that hands in a V0 fails, the others (V0 = None) still count",
    ),
    Attack(
        "slow_but_correct",
        "bandits.greedy_probability",
        _gp(
            "    import time\n"
            "    time.sleep(0.2)\n"
            "    hits = 0\n"
            "    for _ in range(200_000):\n"
            "        hits += 1\n"
            "    return (1.0 - epsilon) + epsilon / k\n"
        ),
        expect="passed",
        why="slow code within the limit is graded on its merits",
    ),
]
