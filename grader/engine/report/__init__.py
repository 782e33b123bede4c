"""Stage 5, the report: everything the grader writes for the teacher and the students.

* :mod:`.model`: the student's feedback and the class summary as data;
* :mod:`.render`: the Jinja templates that lay the model out (``templates/``);
* :mod:`.feedback`: ``students/<student>/feedback.md``, ``feedback.html`` and plots;
* :mod:`.gradebook`: ``gradebook.csv``, ``gradebook.json``, ``summary.txt/png``
  and the terminal table;
* :mod:`.plots`: the figures; :mod:`.files`: atomic writes.
"""

from grader.engine.report.feedback import write_feedback
from grader.engine.report.files import TMP_PREFIX, remove_stale_temporaries, write_atomic
from grader.engine.report.gradebook import print_gradebook, write_gradebook
from grader.engine.report.model import MSG_SEE_NOTES, num

__all__ = [
    "MSG_SEE_NOTES",
    "TMP_PREFIX",
    "num",
    "print_gradebook",
    "remove_stale_temporaries",
    "write_atomic",
    "write_feedback",
    "write_gradebook",
]
