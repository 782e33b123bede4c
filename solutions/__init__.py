"""The hidden reference implementation: one module per topic of the lecture.

Students never receive this package (``python -m grader release`` leaves it out)
and code run by the grader on a student's behalf cannot import it.  Every function
has exactly the signature fixed in the curriculum, so the grader can call the
reference and a student's answer the same way.
"""

TOPICS = (
    "bandits",
    "model_based",
    "direct_evaluation",
    "td_learning",
    "q_learning",
    "exploration",
)
